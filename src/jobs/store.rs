//! The job store: jobs and tasks in SQLite (one file, the default) or PostgreSQL (a fleet),
//! through `sqlx`'s `Any` driver, so one set of queries serves both.
//!
//! A task is claimed by an `UPDATE` of one queued row (a task whose lease ran out is queued
//! again by every replica's sweep); on PostgreSQL the row is picked `FOR UPDATE SKIP LOCKED`,
//! so replicas claiming at once take different tasks, and on SQLite the database's single
//! writer does the same. A task's answer is written only by the holder of its lease, once.
//!
//! Every change is one transaction, announced with its commit: a submission; a claim with its
//! job's start; a renewal with its progress; a task's answer with its job's count and, after
//! its last task, the job's end. Claims and renewals commit without waiting for the log's flush
//! (a crash may lose them: the lease protocol recovers what it loses); the rest wait for it.

use std::borrow::Cow;
use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;

use serde_json::Value;
use sqlx::any::{AnyPoolOptions, AnyRow};
use sqlx::migrate::{Migration, MigrationSource, MigrationType, Migrator};
use sqlx::pool::PoolConnection;
use sqlx::{Any, AnyConnection, AnyPool, Row, Transaction};
use thiserror::Error;

use super::answers::{Answer, AnswerGroups, Written};
use super::events::{CHANNEL, JobEvents, MAX_NOTICE, Notice};
use super::model::{JobRecord, JobState, NewJob, Page, TaskOutcome};
use super::now_ms;
use super::submissions::{Stored, Submission, Submissions};

/// Why the store could not do what was asked.
#[derive(Debug, Error)]
pub enum StoreError {
    /// The database did not answer (or answered an error).
    #[error("the job store is unavailable: {0}")]
    Unavailable(String),
    /// As many jobs are waiting or running as the service takes.
    #[error("the job queue is full ({0} jobs waiting or running)")]
    Full(usize),
    /// The `Idempotency-Key` was used before with another body.
    #[error("this Idempotency-Key was used with another request body")]
    KeyReused,
    /// The URL names no database this service can use.
    #[error("SDMC_DATABASE_URL: {0}")]
    BadUrl(String),
}

impl From<sqlx::Error> for StoreError {
    fn from(e: sqlx::Error) -> Self {
        StoreError::Unavailable(e.to_string())
    }
}

/// Which database.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Backend {
    Sqlite,
    Postgres,
}

/// The migrations, embedded in the binary.
#[derive(Debug)]
struct Embedded;

impl<'s> MigrationSource<'s> for Embedded {
    fn resolve(
        self,
    ) -> Pin<Box<dyn Future<Output = Result<Vec<Migration>, sqlx::error::BoxDynError>> + Send + 's>>
    {
        Box::pin(async {
            Ok(vec![
                Migration::new(
                    1,
                    Cow::Borrowed("jobs"),
                    MigrationType::Simple,
                    Cow::Borrowed(include_str!("../../migrations/0001_jobs.sql")),
                    false,
                ),
                Migration::new(
                    2,
                    Cow::Borrowed("job owner"),
                    MigrationType::Simple,
                    Cow::Borrowed(include_str!("../../migrations/0002_job_owner.sql")),
                    false,
                ),
                Migration::new(
                    3,
                    Cow::Borrowed("task points"),
                    MigrationType::Simple,
                    Cow::Borrowed(include_str!("../../migrations/0003_task_points.sql")),
                    false,
                ),
                Migration::new(
                    4,
                    Cow::Borrowed("open count"),
                    MigrationType::Simple,
                    Cow::Borrowed(include_str!("../../migrations/0004_open_count.sql")),
                    false,
                ),
            ])
        })
    }
}

/// A task claimed by a worker.
#[derive(Debug, Clone, PartialEq)]
pub struct Claimed {
    /// Its job.
    pub job_id: String,
    /// Its index in the job.
    pub idx: i64,
    /// Its request.
    pub request: Value,
    /// Claims of it so far, this one included.
    pub attempts: i64,
    /// The job's points it carries.
    pub points: i64,
}

/// What a lease renewal found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Renewal {
    /// The lease is extended; go on.
    Held,
    /// The job is to be cancelled.
    Cancel,
    /// The lease is someone else's now (it ran out and the task was claimed again): stop,
    /// and write nothing.
    Lost,
}

/// A job's columns but its result.
macro_rules! job_fields {
    () => {
        "id, kind, owner, state, created_ms, started_ms, finished_ms, tasks_total, tasks_done, \
         points_total, points_done, progress, problem, cancel_requested, version, \
         (SELECT CAST(COALESCE(SUM(t.attempts), 0) AS BIGINT) FROM tasks t \
         WHERE t.job_id = jobs.id) AS attempts"
    };
}

/// A job's columns, as [`job_from`] reads them.
const JOB_COLUMNS: &str = concat!(job_fields!(), ", result");

/// A job's columns without its result, as a change is announced: what a change statement
/// returns.
const CHANGE_COLUMNS: &str = concat!(job_fields!(), ", CAST(NULL AS TEXT) AS result");

/// How a job's answer is made from its kind, its request and its tasks' outcomes, in order;
/// `None` when there is none to make.
pub type Merge = dyn Fn(&str, &Value, &[TaskOutcome]) -> Option<TaskOutcome> + Send + Sync;

/// The job store.
#[derive(Clone)]
pub struct Store {
    /// Reads.
    pool: AnyPool,
    /// Changes: on SQLite one connection of its own, on PostgreSQL the pool.
    writer: AnyPool,
    backend: Backend,
    merge: Arc<Merge>,
    events: Arc<JobEvents>,
    submissions: Submissions,
    answers: Arc<AnswerGroups>,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store")
            .field("backend", &self.backend)
            .finish_non_exhaustive()
    }
}

/// The answer of a job of one task: that task's outcome (the default [`Merge`]).
pub fn single_task(_kind: &str, _request: &Value, outcomes: &[TaskOutcome]) -> Option<TaskOutcome> {
    match outcomes {
        [one] => Some(one.clone()),
        _ => None,
    }
}

/// The answer a failed job keeps: the one its problem carries (an unmet `require`), if any.
fn kept_answer(problem: &Value) -> Option<Value> {
    problem.get("answer").cloned()
}

/// The `NOTIFY` payload announcing `job`'s change: the job, or its id alone when the job is
/// too large for a notice.
fn notice(job: JobRecord) -> String {
    let id = job.id.clone();
    let whole = serde_json::to_string(&Notice {
        id: id.clone(),
        job: Some(job),
    })
    .unwrap_or_default();
    if whole.len() <= MAX_NOTICE {
        whole
    } else {
        serde_json::to_string(&Notice { id, job: None }).unwrap_or_default()
    }
}

fn json(text: Option<String>) -> Option<Value> {
    text.and_then(|t| serde_json::from_str(&t).ok())
}

fn job_from(row: &AnyRow) -> Result<JobRecord, sqlx::Error> {
    let state: String = row.try_get("state")?;
    Ok(JobRecord {
        id: row.try_get("id")?,
        kind: row.try_get("kind")?,
        owner: row.try_get("owner")?,
        state: JobState::parse(&state).unwrap_or(JobState::Failed),
        created_ms: row.try_get("created_ms")?,
        started_ms: row.try_get("started_ms")?,
        finished_ms: row.try_get("finished_ms")?,
        tasks_total: row.try_get("tasks_total")?,
        tasks_done: row.try_get("tasks_done")?,
        points_total: row.try_get("points_total")?,
        points_done: row.try_get("points_done")?,
        attempts: row.try_get("attempts")?,
        progress: json(row.try_get("progress")?),
        result: json(row.try_get("result")?),
        problem: json(row.try_get("problem")?),
        cancel_requested: row.try_get::<i64, _>("cancel_requested")? != 0,
        version: row.try_get("version")?,
    })
}

/// A writer connection whose commits do not wait for the disk ([`Store::unflushed`]). One
/// dropped before [`Unflushed::release`] (an error on the way) is closed, not given back: no
/// other change may commit on it unflushed.
struct Unflushed {
    conn: Option<PoolConnection<Any>>,
    sqlite: bool,
}

impl Unflushed {
    /// A transaction on it.
    async fn begin(&mut self) -> Result<Transaction<'_, Any>, StoreError> {
        let conn = self.conn.as_mut().expect("held until released");
        let mut tx = sqlx::Connection::begin(&mut **conn).await?;
        if !self.sqlite {
            sqlx::query("SET LOCAL synchronous_commit = off")
                .execute(&mut *tx)
                .await?;
        }
        Ok(tx)
    }

    /// Gives the connection back to the pool, its commits waiting for the disk again.
    async fn release(mut self) {
        let Some(mut conn) = self.conn.take() else {
            return;
        };
        if self.sqlite
            && let Err(err) = sqlx::query("PRAGMA synchronous = FULL")
                .execute(&mut *conn)
                .await
        {
            tracing::warn!(%err, "setting a job store connection back to synchronous commits");
            conn.close_on_drop();
        }
    }
}

impl Drop for Unflushed {
    fn drop(&mut self) {
        if let Some(conn) = self.conn.as_mut()
            && self.sqlite
        {
            conn.close_on_drop();
        }
    }
}

/// What the caller of [`Store::finish_in`] has read already, so that it is not read again.
#[derive(Clone, Copy)]
struct Known<'a> {
    /// The job as it stands in this transaction ([`CHANGE_COLUMNS`] and `request`).
    job: Option<&'a AnyRow>,
    /// How its task ended, when the job may have only one.
    outcome: Option<&'a TaskOutcome>,
}

impl Known<'_> {
    const NOTHING: Known<'static> = Known {
        job: None,
        outcome: None,
    };
}

/// Runs `sql`, a change of one job that binds its id and one number and returns the job's row,
/// for each `(id, number)` in order: the rows, as [`Store::commit`] announces them.
async fn change_each(
    conn: &mut AnyConnection,
    sql: &str,
    jobs: &[(&str, i64)],
) -> Result<Vec<Option<AnyRow>>, StoreError> {
    let mut changed = Vec::with_capacity(jobs.len());
    for (job, number) in jobs {
        changed.push(
            sqlx::query(sql)
                .bind(*job)
                .bind(*number)
                .fetch_optional(&mut *conn)
                .await?,
        );
    }
    Ok(changed)
}

/// Counts `n` more ended jobs, last in the caller's transaction: the counter stays locked
/// only until the commit.
async fn count_ended(conn: &mut AnyConnection, n: i64) -> Result<(), StoreError> {
    if n > 0 {
        sqlx::query("UPDATE job_counts SET n = n + $1 WHERE name = 'ended'")
            .bind(n)
            .execute(&mut *conn)
            .await?;
    }
    Ok(())
}

/// How job `id`'s tasks ended, in order.
async fn task_outcomes(conn: &mut AnyConnection, id: &str) -> Result<Vec<TaskOutcome>, StoreError> {
    let rows =
        sqlx::query("SELECT state, result, problem FROM tasks WHERE job_id = $1 ORDER BY idx")
            .bind(id)
            .fetch_all(&mut *conn)
            .await?;
    let mut outcomes = Vec::with_capacity(rows.len());
    for row in &rows {
        let state: String = row.try_get("state")?;
        let result = json(row.try_get("result")?);
        let problem = json(row.try_get("problem")?);
        outcomes.push(match state.as_str() {
            "succeeded" => TaskOutcome::Succeeded(result.unwrap_or(Value::Null)),
            "failed" => TaskOutcome::Failed(problem.unwrap_or(Value::Null)),
            _ => TaskOutcome::Cancelled(result),
        });
    }
    Ok(outcomes)
}

impl Store {
    /// Opens the store at `url` (`sqlite://PATH`, the file created when missing, or
    /// `postgres://...`) and brings its schema up to date, with the default pool.
    pub async fn open(url: &str) -> Result<Self, StoreError> {
        Self::open_pooled(url, None).await
    }

    /// [`Store::open`] with at most `pool` connections (default 4 for SQLite, 8 for
    /// PostgreSQL). A statement waits up to 3 s for a connection, then fails: a worker tries
    /// again, a route answers 503.
    pub async fn open_pooled(url: &str, pool: Option<u32>) -> Result<Self, StoreError> {
        sqlx::any::install_default_drivers();
        let (backend, url) = if let Some(path) = url.strip_prefix("sqlite://") {
            if path.is_empty() {
                return Err(StoreError::BadUrl("a sqlite:// URL needs a path".into()));
            }
            let sep = if path.contains('?') { '&' } else { '?' };
            let url = if path.contains("mode=") {
                url.to_string()
            } else {
                format!("{url}{sep}mode=rwc")
            };
            (Backend::Sqlite, url)
        } else if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            (Backend::Postgres, url.to_string())
        } else {
            return Err(StoreError::BadUrl(
                "must start with sqlite:// or postgres://".into(),
            ));
        };
        if backend == Backend::Sqlite {
            // Write-ahead logging: a commit appends to the log and syncs it once, where the
            // rollback journal syncs the journal and then the database at every commit; readers
            // no longer wait on the writer. The mode is the file's, set once here before the
            // pool opens (it needs the only connection); `synchronous` stays FULL, so an
            // acknowledged job survives a power cut too.
            let mut conn = <sqlx::AnyConnection as sqlx::Connection>::connect(&url).await?;
            sqlx::query("PRAGMA journal_mode = WAL")
                .execute(&mut conn)
                .await?;
            sqlx::Connection::close(conn).await?;
        }
        // A SQLite connection is a file handle in this process: it is not pinged before each
        // use (a round trip to its thread per statement is what SQLite costs here).
        let sqlite = backend == Backend::Sqlite;
        let pool = AnyPoolOptions::new()
            .max_connections(pool.unwrap_or(if sqlite { 4 } else { 8 }))
            .acquire_timeout(Duration::from_secs(3))
            .test_before_acquire(!sqlite)
            .connect(&url)
            .await?;
        let migrator = Migrator::new(Embedded)
            .await
            .map_err(|e| StoreError::Unavailable(e.to_string()))?;
        migrator
            .run(&pool)
            .await
            .map_err(|e| StoreError::Unavailable(e.to_string()))?;
        // Every change goes through `writer`. On SQLite that is one connection: the database
        // has one writer at a time, and writers that contend for it sleep in SQLite's busy
        // handler (a millisecond and more each time) where here they queue for the connection
        // and go the moment it is free. Reads (a job, a listing, the counts) have the pool.
        let writer = if sqlite {
            AnyPoolOptions::new()
                .max_connections(1)
                .acquire_timeout(Duration::from_secs(3))
                .test_before_acquire(false)
                .connect(&url)
                .await?
        } else {
            pool.clone()
        };
        let store = Self {
            submissions: Submissions::start(writer.clone(), !sqlite),
            writer,
            pool,
            backend,
            merge: Arc::new(single_task),
            events: Arc::new(JobEvents::default()),
            answers: Arc::new(AnswerGroups::default()),
        };
        if backend == Backend::Sqlite {
            store.events.set_live(true);
        } else {
            tokio::spawn(listen(
                store.pool.clone(),
                Arc::downgrade(&store.events),
                url,
            ));
        }
        Ok(store)
    }

    /// The followers of this replica's jobs: every change this store makes, or (on PostgreSQL)
    /// any replica's store makes, is announced to them.
    pub fn events(&self) -> &Arc<JobEvents> {
        &self.events
    }

    /// Commits `tx` and announces its changes, each the row a change statement returned
    /// ([`CHANGE_COLUMNS`]; none when nothing changed), in the order made: on PostgreSQL by
    /// `NOTIFY` inside the transaction, so that every replica hears a change exactly when it is
    /// committed, and never one that was rolled back; on SQLite to this replica's followers
    /// once it is committed.
    async fn commit(
        &self,
        mut tx: Transaction<'_, Any>,
        changes: &[Option<AnyRow>],
    ) -> Result<(), StoreError> {
        let jobs = changes
            .iter()
            .flatten()
            .map(job_from)
            .collect::<Result<Vec<_>, _>>()?;
        if self.backend == Backend::Postgres {
            if !jobs.is_empty() {
                // Every notice in one statement: `pg_notify($1, $2), pg_notify($1, $3), ...`.
                let calls = (2..jobs.len() + 2)
                    .map(|i| format!("pg_notify($1, ${i})"))
                    .collect::<Vec<_>>()
                    .join(", ");
                let sql = format!("SELECT {calls}");
                let mut query = sqlx::query(&sql).bind(CHANNEL);
                for job in jobs {
                    query = query.bind(notice(job));
                }
                query.execute(&mut *tx).await?;
            }
            tx.commit().await?;
        } else {
            tx.commit().await?;
            jobs.into_iter().for_each(|job| self.events.changed(job));
        }
        Ok(())
    }

    /// The writer's connection for changes whose commits need not wait for the log to reach
    /// the disk: those a crash may lose because the lease protocol recovers them (a claim, a
    /// lease renewal: the task is claimed again once its lease runs out, and a holder whose
    /// claim was lost finds its lease gone and drops its answer). A later waiting commit
    /// flushes these with it, so an answer is never durable while its claim is not. On SQLite
    /// the connection's `synchronous` is NORMAL until [`Unflushed::release`] (in write-ahead
    /// logging a commit then appends to the log and returns); on PostgreSQL each transaction
    /// begun by [`Unflushed::begin`] sets `synchronous_commit = off` for itself.
    async fn unflushed(&self) -> Result<Unflushed, StoreError> {
        let mut conn = self.writer.acquire().await?;
        let sqlite = self.backend == Backend::Sqlite;
        if sqlite {
            sqlx::query("PRAGMA synchronous = NORMAL")
                .execute(&mut *conn)
                .await?;
        }
        Ok(Unflushed {
            conn: Some(conn),
            sqlite,
        })
    }

    /// The store with `merge` making jobs' answers from their tasks' (by default a job of one
    /// task answers with that task's outcome).
    pub fn with_merge(mut self, merge: Arc<Merge>) -> Self {
        self.merge = merge;
        self
    }

    /// Whether the database answers.
    pub async fn ping(&self) -> bool {
        sqlx::query("SELECT 1").execute(&self.pool).await.is_ok()
    }

    /// Stores `job` with its tasks, queued, under the id `id`; the job stored before under
    /// the same `Idempotency-Key` and body instead, if any (then `false`). At most `max_open`
    /// jobs may be waiting or running.
    pub async fn submit(
        &self,
        id: &str,
        job: &NewJob,
        max_open: usize,
    ) -> Result<(JobRecord, bool), StoreError> {
        // Keys are per owner: another token's key is another key.
        let idempotency = job.idempotency.as_ref().map(|(key, hash)| {
            let key = if job.owner.is_empty() {
                key.clone()
            } else {
                format!("{}:{key}", job.owner)
            };
            (key, hash.clone())
        });
        if let Some((key, hash)) = &idempotency
            && let Some(existing) = self.by_key(key, hash).await?
        {
            return Ok((existing, false));
        }
        let submission = Submission::new(id, job, idempotency.clone(), now_ms(), max_open);
        match self.submissions.store(submission).await? {
            Stored::New(record) => Ok((*record, true)),
            Stored::Full => Err(StoreError::Full(max_open)),
            // Another submission with the same key got there first.
            Stored::KeyTaken => {
                let (key, hash) = idempotency.unwrap_or_default();
                let existing = self.by_key(&key, &hash).await?;
                existing.map(|job| (job, false)).ok_or_else(|| {
                    StoreError::Unavailable("a job's Idempotency-Key vanished".into())
                })
            }
        }
    }

    /// The job stored under `key`, when its body hash is `hash`; [`StoreError::KeyReused`]
    /// when it is another.
    async fn by_key(&self, key: &str, hash: &str) -> Result<Option<JobRecord>, StoreError> {
        let row = sqlx::query("SELECT id, body_hash FROM jobs WHERE idempotency_key = $1")
            .bind(key)
            .fetch_optional(&self.pool)
            .await?;
        let Some(row) = row else { return Ok(None) };
        let stored_hash: Option<String> = row.try_get("body_hash")?;
        if stored_hash.as_deref() != Some(hash) {
            return Err(StoreError::KeyReused);
        }
        let id: String = row.try_get("id")?;
        self.get(&id).await
    }

    /// The job `id`, if stored.
    pub async fn get(&self, id: &str) -> Result<Option<JobRecord>, StoreError> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1");
        let row = sqlx::query(&sql)
            .bind(id)
            .fetch_optional(&self.pool)
            .await?;
        Ok(row.map(|r| job_from(&r)).transpose()?)
    }

    /// Up to `limit` of `owner`'s jobs (in `state`, when given), oldest first, from `cursor` on.
    pub async fn list(
        &self,
        owner: &str,
        state: Option<JobState>,
        limit: usize,
        cursor: Option<(i64, String)>,
    ) -> Result<Page, StoreError> {
        let (after_ms, after_id) = cursor.unwrap_or((i64::MIN, String::new()));
        let state_clause = if state.is_some() {
            "AND state = $5"
        } else {
            ""
        };
        let sql = format!(
            "SELECT {JOB_COLUMNS} FROM jobs WHERE owner = $4 \
             AND (created_ms > $1 OR (created_ms = $1 AND id > $2)) \
             {state_clause} ORDER BY created_ms, id LIMIT $3"
        );
        let mut query = sqlx::query(&sql)
            .bind(after_ms)
            .bind(after_id)
            .bind(limit as i64 + 1)
            .bind(owner);
        if let Some(s) = state {
            query = query.bind(s.as_str());
        }
        let rows = query.fetch_all(&self.pool).await?;
        let mut jobs = rows.iter().map(job_from).collect::<Result<Vec<_>, _>>()?;
        let next_cursor = if jobs.len() > limit {
            jobs.truncate(limit);
            jobs.last().map(|j| format!("{}.{}", j.created_ms, j.id))
        } else {
            None
        };
        Ok(Page { jobs, next_cursor })
    }

    /// Asks for the job's cancellation: its queued tasks end at once, its running ones at
    /// their next lease renewal. The job as it then stands, if stored.
    pub async fn cancel(&self, id: &str) -> Result<Option<JobRecord>, StoreError> {
        let now = now_ms();
        let open = sqlx::query(
            "SELECT 1 AS n FROM jobs \
             WHERE id = $1 AND state IN ('queued', 'running') AND cancel_requested = 0",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        if open.is_some() {
            // The queued tasks' end, the request and the job's count of ended tasks in one
            // transaction, so that the count always says when every task has ended. The tasks
            // are locked before their job, as a claim and an answer lock them: two
            // transactions never wait on each other's rows.
            let mut tx = self.writer.begin().await?;
            let ended = sqlx::query(
                "UPDATE tasks SET state = 'cancelled' WHERE job_id = $1 AND state = 'queued' \
                 RETURNING idx",
            )
            .bind(id)
            .fetch_all(&mut *tx)
            .await?;
            // Their points were never computed: the count of points done stays as it is.
            let sql = format!(
                "UPDATE jobs SET cancel_requested = 1, tasks_done = tasks_done + $2, \
                 version = version + 1 \
                 WHERE id = $1 AND state IN ('queued', 'running') AND cancel_requested = 0 \
                 RETURNING {CHANGE_COLUMNS}"
            );
            let requested = sqlx::query(&sql)
                .bind(id)
                .bind(ended.len() as i64)
                .fetch_optional(&mut *tx)
                .await?;
            if requested.is_some() {
                let finished = self.finish_in(&mut tx, id, now, Known::NOTHING).await?;
                self.commit(tx, &[requested, finished]).await?;
            } else {
                // Ended, or cancelled by another request, since it was read: nothing to do.
                tx.rollback().await?;
            }
        }
        self.get(id).await
    }

    /// Queues again the tasks whose lease ran out with fewer than `max_attempts` claims (their
    /// replica stopped renewing it: it died, or lost the database), for any replica to claim;
    /// how many. Their holder, should it come back, finds its lease gone and drops its answer.
    /// Each replica's sweep does this once a second, so a claim never reads the running tasks.
    pub async fn requeue_expired(&self, max_attempts: u32) -> Result<u64, StoreError> {
        Ok(sqlx::query(
            "UPDATE tasks SET state = 'queued', lease_owner = NULL, lease_until_ms = NULL \
             WHERE state = 'running' AND lease_until_ms < $1 AND attempts < $2",
        )
        .bind(now_ms())
        .bind(max_attempts as i64)
        .execute(&self.writer)
        .await?
        .rows_affected())
    }

    /// Fails the tasks whose lease ran out after `max_attempts` claims (their replica kept
    /// dying), each with its job's count of ended tasks in the same transaction; the jobs that
    /// had no other task left then end by [`Store::finish_ended`]. The number failed.
    pub async fn fail_abandoned(&self, max_attempts: u32) -> Result<u64, StoreError> {
        let now = now_ms();
        let mut tx = self.writer.begin().await?;
        let abandoned: Vec<(String, i64)> = sqlx::query(
            "UPDATE tasks SET state = 'failed', problem = $3, lease_owner = NULL \
             WHERE state = 'running' AND lease_until_ms < $1 AND attempts >= $2 \
             RETURNING job_id, points",
        )
        .bind(now)
        .bind(max_attempts as i64)
        .bind(
            serde_json::json!({
                "type": "about:blank",
                "title": "Task abandoned",
                "status": 500,
                "detail": format!(
                    "the task's replica stopped renewing its lease {max_attempts} times"
                ),
            })
            .to_string(),
        )
        .fetch_all(&mut *tx)
        .await?
        .iter()
        .map(|r| Ok((r.try_get("job_id")?, r.try_get("points")?)))
        .collect::<Result<_, sqlx::Error>>()?;
        let sql = format!(
            "UPDATE jobs SET tasks_done = tasks_done + 1, points_done = points_done + $2, \
             version = version + 1 WHERE id = $1 RETURNING {CHANGE_COLUMNS}"
        );
        let jobs: Vec<(&str, i64)> = abandoned.iter().map(|(j, p)| (j.as_str(), *p)).collect();
        let changed = change_each(&mut tx, &sql, &jobs).await?;
        self.commit(tx, &changed).await?;
        Ok(abandoned.len() as u64)
    }

    /// Claims a queued task for `owner` under a lease of `lease`, the oldest first. (A task
    /// whose lease ran out is queued again by [`Store::requeue_expired`].)
    pub async fn claim(
        &self,
        owner: &str,
        lease: Duration,
        max_attempts: u32,
    ) -> Result<Option<Claimed>, StoreError> {
        Ok(self
            .claim_many(owner, lease, max_attempts, 1)
            .await?
            .into_iter()
            .next())
    }

    /// Claims up to `limit` queued tasks for `owner` under a lease of `lease` each, the oldest
    /// first, in claim order; none when none is queued.
    pub async fn claim_many(
        &self,
        owner: &str,
        lease: Duration,
        max_attempts: u32,
        limit: usize,
    ) -> Result<Vec<Claimed>, StoreError> {
        let now = now_ms();
        let lock = if self.backend == Backend::Postgres {
            "FOR UPDATE SKIP LOCKED"
        } else {
            ""
        };
        // One index range read in claim order (`tasks_to_claim`), stopping at the `limit`th
        // task it may take. The claim and its jobs' start are one transaction: one commit,
        // announced with it.
        let sql = format!(
            "UPDATE tasks SET state = 'running', lease_owner = $1, lease_until_ms = $2, \
             attempts = attempts + 1 \
             WHERE (job_id, idx) IN (SELECT job_id, idx FROM tasks \
                 WHERE state = 'queued' AND attempts < $3 \
                 ORDER BY state, created_ms, job_id, idx LIMIT $4 {lock}) \
             RETURNING job_id, idx, request, attempts, points, created_ms"
        );
        let mut conn = self.unflushed().await?;
        let mut tx = conn.begin().await?;
        let rows = sqlx::query(&sql)
            .bind(owner)
            .bind(now + lease.as_millis() as i64)
            .bind(max_attempts as i64)
            .bind(limit.max(1) as i64)
            .fetch_all(&mut *tx)
            .await?;
        if rows.is_empty() {
            tx.rollback().await?;
            conn.release().await;
            return Ok(Vec::new());
        }
        let mut claimed = Vec::with_capacity(rows.len());
        for row in &rows {
            let created: i64 = row.try_get("created_ms")?;
            let task = Claimed {
                job_id: row.try_get("job_id")?,
                idx: row.try_get("idx")?,
                request: json(row.try_get("request")?).unwrap_or(Value::Null),
                attempts: row.try_get("attempts")?,
                points: row.try_get("points")?,
            };
            claimed.push((created, task));
        }
        // `RETURNING` gives the rows in no promised order: the claim order again.
        claimed.sort_by(|(a, x), (b, y)| (a, &x.job_id, x.idx).cmp(&(b, &y.job_id, y.idx)));
        let claimed: Vec<Claimed> = claimed.into_iter().map(|(_, task)| task).collect();
        // Each job started once, in the order of their ids, as answers lock them: two
        // replicas' transactions never wait on each other's jobs in a circle.
        let mut jobs: Vec<&str> = claimed.iter().map(|t| t.job_id.as_str()).collect();
        jobs.sort_unstable();
        jobs.dedup();
        let sql = format!(
            "UPDATE jobs SET state = 'running', started_ms = COALESCE(started_ms, $2), \
             version = version + 1 WHERE id = $1 AND state = 'queued' RETURNING {CHANGE_COLUMNS}"
        );
        let jobs: Vec<(&str, i64)> = jobs.into_iter().map(|job| (job, now)).collect();
        let started = change_each(&mut tx, &sql, &jobs).await?;
        self.commit(tx, &started).await?;
        conn.release().await;
        Ok(claimed)
    }

    /// Gives `owner`'s claims of `tasks` back to the queue before any of them started (a
    /// batch that ran long): they are claimed again as if never claimed. How many were still
    /// `owner`'s.
    pub async fn unclaim(&self, tasks: &[Claimed], owner: &str) -> Result<u64, StoreError> {
        let mut conn = self.unflushed().await?;
        let mut tx = conn.begin().await?;
        let mut given = 0;
        for task in tasks {
            given += sqlx::query(
                "UPDATE tasks SET state = 'queued', lease_owner = NULL, lease_until_ms = NULL, \
                 attempts = attempts - 1 \
                 WHERE job_id = $1 AND idx = $2 AND lease_owner = $3 AND state = 'running'",
            )
            .bind(&task.job_id)
            .bind(task.idx)
            .bind(owner)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        }
        tx.commit().await?;
        conn.release().await;
        Ok(given)
    }

    /// Renews `owner`'s lease on the task for `lease` more, with its latest `progress`
    /// (also the job's, when the job is this one task).
    pub async fn renew(
        &self,
        task: &Claimed,
        owner: &str,
        lease: Duration,
        progress: Option<&Value>,
    ) -> Result<Renewal, StoreError> {
        let now = now_ms();
        let progress = progress.map(Value::to_string);
        let mut conn = self.unflushed().await?;
        let mut tx = conn.begin().await?;
        let held = sqlx::query(
            "UPDATE tasks SET lease_until_ms = $1, progress = COALESCE($2, progress) \
             WHERE job_id = $3 AND idx = $4 AND lease_owner = $5 AND state = 'running'",
        )
        .bind(now + lease.as_millis() as i64)
        .bind(progress.clone())
        .bind(&task.job_id)
        .bind(task.idx)
        .bind(owner)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        if held == 0 {
            tx.rollback().await?;
            conn.release().await;
            return Ok(Renewal::Lost);
        }
        let mut reported = None;
        if let Some(p) = progress {
            let sql = format!(
                "UPDATE jobs SET progress = $1, version = version + 1 \
                 WHERE id = $2 AND tasks_total = 1 AND (progress IS NULL OR progress <> $1) \
                 RETURNING {CHANGE_COLUMNS}"
            );
            reported = sqlx::query(&sql)
                .bind(p)
                .bind(&task.job_id)
                .fetch_optional(&mut *tx)
                .await?;
        }
        let cancel: i64 = sqlx::query("SELECT cancel_requested FROM jobs WHERE id = $1")
            .bind(&task.job_id)
            .fetch_one(&mut *tx)
            .await?
            .try_get("cancel_requested")?;
        self.commit(tx, &[reported]).await?;
        conn.release().await;
        Ok(if cancel != 0 {
            Renewal::Cancel
        } else {
            Renewal::Held
        })
    }

    /// Records how `owner`'s task ended; false when the lease was no longer `owner`'s (the
    /// answer is then dropped: the task's new holder writes its own). The job ends with its
    /// last task. Safe to retry after an error: a try that was written counts as done.
    pub async fn complete(
        &self,
        task: &Claimed,
        owner: &str,
        outcome: &TaskOutcome,
        progress: Option<&Value>,
    ) -> Result<bool, StoreError> {
        let answer = Answer {
            task: task.clone(),
            owner: owner.to_string(),
            outcome: outcome.clone(),
            progress: progress.cloned(),
        };
        self.complete_all(vec![answer])
            .await
            .pop()
            .expect("one answer, one outcome")
    }

    /// [`Store::complete`] for each of `answers`, committed with every other answer written to
    /// this store meanwhile ([`AnswerGroups`]): whether each was recorded, in order.
    pub async fn complete_all(&self, answers: Vec<Answer>) -> Vec<Result<bool, StoreError>> {
        let tasks: Vec<(Claimed, String)> = answers
            .iter()
            .map(|a| (a.task.clone(), a.owner.clone()))
            .collect();
        let written = self
            .answers
            .write(answers, |group| self.write_answers(group))
            .await;
        let mut recorded = Vec::with_capacity(written.len());
        for ((task, owner), written) in tasks.iter().zip(written) {
            recorded.push(match written {
                Ok(Written::Recorded) => Ok(true),
                Ok(Written::NotHeld) => self.written_before(task, owner).await,
                Err(err) => Err(err),
            });
        }
        recorded
    }

    /// Whether `owner`'s answer to `task` was written already, by an earlier try whose commit
    /// went through but whose reply was lost; then the job may still have to end, and is ended
    /// if so.
    async fn written_before(&self, task: &Claimed, owner: &str) -> Result<bool, StoreError> {
        let ended = sqlx::query(
            "SELECT 1 AS n FROM tasks WHERE job_id = $1 AND idx = $2 AND lease_owner = $3 \
             AND state IN ('succeeded', 'failed', 'cancelled')",
        )
        .bind(&task.job_id)
        .bind(task.idx)
        .bind(owner)
        .fetch_optional(&self.pool)
        .await?
        .is_some();
        if ended {
            self.finish_if_done(&task.job_id, now_ms()).await?;
        }
        Ok(ended)
    }

    /// A group of answers in one transaction: each task's answer and its job's count of ended
    /// tasks (and, after its last task, the job's end), so that either all are written or none
    /// and a retry starts from a consistent store; then one bump of the count of ended jobs,
    /// one announcement and one commit. The group is written in the order of its jobs' ids, so
    /// that two replicas' groups lock the jobs they share in the same order.
    async fn write_answers(&self, group: Vec<Answer>) -> Result<Vec<Written>, StoreError> {
        let mut order: Vec<usize> = (0..group.len()).collect();
        order.sort_by(|&a, &b| {
            let (a, b) = (&group[a].task, &group[b].task);
            (&a.job_id, a.idx).cmp(&(&b.job_id, b.idx))
        });
        let mut written = vec![Written::NotHeld; group.len()];
        let mut changes = Vec::with_capacity(2 * group.len());
        let mut ended_jobs = 0_i64;
        let mut tx = self.writer.begin().await?;
        let count_sql = format!(
            "UPDATE jobs SET tasks_done = tasks_done + 1, points_done = points_done + $3, \
             version = version + 1, \
             progress = CASE WHEN tasks_total = 1 THEN COALESCE($2, progress) ELSE progress END \
             WHERE id = $1 RETURNING {CHANGE_COLUMNS}, request"
        );
        for i in order {
            let Answer {
                task,
                owner,
                outcome,
                progress,
            } = &group[i];
            let (state, result, problem) = match outcome {
                TaskOutcome::Succeeded(v) => ("succeeded", Some(v.to_string()), None),
                TaskOutcome::Failed(p) => ("failed", None, Some(p.to_string())),
                TaskOutcome::Cancelled(v) => ("cancelled", v.as_ref().map(Value::to_string), None),
            };
            let progress = progress.as_ref().map(Value::to_string);
            let held = sqlx::query(
                "UPDATE tasks SET state = $1, result = $2, problem = $3, lease_until_ms = NULL, \
                 progress = COALESCE($7, progress) \
                 WHERE job_id = $4 AND idx = $5 AND lease_owner = $6 AND state = 'running'",
            )
            .bind(state)
            .bind(result)
            .bind(problem)
            .bind(&task.job_id)
            .bind(task.idx)
            .bind(owner)
            .bind(progress.clone())
            .execute(&mut *tx)
            .await?
            .rows_affected();
            if held == 0 {
                continue;
            }
            let counted = sqlx::query(&count_sql)
                .bind(&task.job_id)
                .bind(progress)
                .bind(task.points)
                .fetch_optional(&mut *tx)
                .await?;
            // The job is as the count left it, and a job of one task has this outcome:
            // neither is read again.
            let known = Known {
                job: counted.as_ref(),
                outcome: Some(outcome),
            };
            let ended = self.end_in(&mut tx, &task.job_id, now_ms(), known).await?;
            ended_jobs += i64::from(ended.is_some());
            changes.push(counted);
            changes.push(ended);
            written[i] = Written::Recorded;
        }
        count_ended(&mut tx, ended_jobs).await?;
        self.commit(tx, &changes).await?;
        Ok(written)
    }

    /// Ends every open job whose tasks have all ended (see [`Store::finish_if_done`]): those
    /// whose last answer was recorded by a replica that stopped, or lost the database, before
    /// it could end the job. Their ids.
    pub async fn finish_ended(&self) -> Result<Vec<String>, StoreError> {
        let ids: Vec<String> = sqlx::query(
            "SELECT id FROM jobs WHERE state IN ('queued', 'running') \
             AND tasks_done >= tasks_total",
        )
        .fetch_all(&self.pool)
        .await?
        .iter()
        .map(|r| r.try_get("id"))
        .collect::<Result<_, _>>()?;
        let now = now_ms();
        for id in &ids {
            self.finish_if_done(id, now).await?;
        }
        Ok(ids)
    }

    /// Ends the job when none of its tasks is left to run: cancelled when a cancellation was
    /// asked for (with what the tasks found), failed with the first failed task's problem,
    /// else succeeded with the merged answer. Idempotent: only a job still open is ended.
    pub async fn finish_if_done(&self, id: &str, now: i64) -> Result<(), StoreError> {
        let mut tx = self.writer.begin().await?;
        let ended = self.finish_in(&mut tx, id, now, Known::NOTHING).await?;
        self.commit(tx, &[ended]).await
    }

    /// [`Store::finish_if_done`] inside the caller's transaction: the ending change's row, if
    /// the job ended, counted among the ended jobs.
    async fn finish_in(
        &self,
        conn: &mut AnyConnection,
        id: &str,
        now: i64,
        known: Known<'_>,
    ) -> Result<Option<AnyRow>, StoreError> {
        let ended = self.end_in(conn, id, now, known).await?;
        count_ended(conn, i64::from(ended.is_some())).await?;
        Ok(ended)
    }

    /// [`Store::finish_in`] without the count of ended jobs, which the caller bumps.
    async fn end_in(
        &self,
        conn: &mut AnyConnection,
        id: &str,
        now: i64,
        known: Known<'_>,
    ) -> Result<Option<AnyRow>, StoreError> {
        let merge = &self.merge;
        // The job's count of ended tasks is written with each task's end (one transaction), so
        // it says whether any task is left without reading the tasks.
        let read;
        let row = match known.job {
            Some(row) => row,
            None => {
                read = sqlx::query(
                    "SELECT kind, request, state, tasks_total, tasks_done, cancel_requested \
                     FROM jobs WHERE id = $1",
                )
                .bind(id)
                .fetch_optional(&mut *conn)
                .await?;
                let Some(row) = read.as_ref() else {
                    return Ok(None);
                };
                row
            }
        };
        let state: String = row.try_get("state")?;
        let (total, done): (i64, i64) = (row.try_get("tasks_total")?, row.try_get("tasks_done")?);
        if JobState::parse(&state).is_none_or(JobState::is_final) || done < total {
            return Ok(None);
        }
        let kind: String = row.try_get("kind")?;
        let cancel_requested = row.try_get::<i64, _>("cancel_requested")? != 0;
        let request = json(row.try_get("request")?).unwrap_or(Value::Null);
        let outcomes = match known.outcome {
            Some(outcome) if total == 1 => vec![outcome.clone()],
            _ => task_outcomes(conn, id).await?,
        };
        let first_problem = outcomes.iter().find_map(|o| match o {
            TaskOutcome::Failed(p) => Some(p.clone()),
            _ => None,
        });
        let (state, result, problem) = if cancel_requested {
            let found = merge(&kind, &request, &outcomes).and_then(|o| match o {
                TaskOutcome::Succeeded(v) | TaskOutcome::Cancelled(Some(v)) => Some(v),
                _ => None,
            });
            (JobState::Cancelled, found, None)
        } else if let Some(p) = first_problem {
            (JobState::Failed, kept_answer(&p), Some(p))
        } else {
            match merge(&kind, &request, &outcomes) {
                Some(TaskOutcome::Succeeded(v)) => (JobState::Succeeded, Some(v), None),
                Some(TaskOutcome::Failed(p)) => (JobState::Failed, kept_answer(&p), Some(p)),
                Some(TaskOutcome::Cancelled(v)) => (JobState::Cancelled, v, None),
                None => (JobState::Cancelled, None, None),
            }
        };
        let sql = format!(
            "UPDATE jobs SET state = $1, result = $2, problem = $3, finished_ms = $4, \
             version = version + 1 WHERE id = $5 AND state IN ('queued', 'running') \
             RETURNING {CHANGE_COLUMNS}"
        );
        let ended = sqlx::query(&sql)
            .bind(state.as_str())
            .bind(result.map(|v| v.to_string()))
            .bind(problem.map(|v| v.to_string()))
            .bind(now)
            .bind(id)
            .fetch_optional(&mut *conn)
            .await?;
        Ok(ended)
    }

    /// Deletes the jobs that ended before `before_ms`, with their tasks; how many.
    pub async fn expire(&self, before_ms: i64) -> Result<u64, StoreError> {
        sqlx::query(
            "DELETE FROM tasks WHERE job_id IN \
             (SELECT id FROM jobs WHERE finished_ms IS NOT NULL AND finished_ms < $1)",
        )
        .bind(before_ms)
        .execute(&self.writer)
        .await?;
        Ok(
            sqlx::query("DELETE FROM jobs WHERE finished_ms IS NOT NULL AND finished_ms < $1")
                .bind(before_ms)
                .execute(&self.writer)
                .await?
                .rows_affected(),
        )
    }

    /// Jobs by state, tasks waiting to be claimed, and claims of all tasks so far: for
    /// `/metrics`.
    pub async fn counts(&self) -> Result<(Vec<(String, i64)>, i64, i64), StoreError> {
        let by_state = sqlx::query("SELECT state, COUNT(*) AS n FROM jobs GROUP BY state")
            .fetch_all(&self.pool)
            .await?
            .iter()
            .map(|r| Ok((r.try_get("state")?, r.try_get("n")?)))
            .collect::<Result<Vec<_>, sqlx::Error>>()?;
        let queued: i64 = sqlx::query("SELECT COUNT(*) AS n FROM tasks WHERE state = 'queued'")
            .fetch_one(&self.pool)
            .await?
            .try_get("n")?;
        let attempts: i64 =
            sqlx::query("SELECT CAST(COALESCE(SUM(attempts), 0) AS BIGINT) AS n FROM tasks")
                .fetch_one(&self.pool)
                .await?
                .try_get("n")?;
        Ok((by_state, queued, attempts))
    }
}

/// On PostgreSQL: hears every replica's announcements on one connection `LISTEN`ing on
/// [`CHANNEL`] and hands each to this replica's followers of its job, reading the job from `pool`
/// when its notice was too large to carry it. A lost connection is made again and the followers
/// told to read their jobs (what was announced meanwhile is lost). It stops at its first notice
/// or reconnection after the store's last handle is gone.
async fn listen(pool: AnyPool, events: std::sync::Weak<JobEvents>, url: String) {
    use sqlx::postgres::PgListener;
    let mut listener: Option<PgListener> = None;
    loop {
        if events.strong_count() == 0 {
            return;
        }
        let Some(heard) = listener.as_mut() else {
            match PgListener::connect(&url).await {
                Ok(mut l) => match l.listen(CHANNEL).await {
                    Ok(()) => {
                        listener = Some(l);
                        if let Some(events) = events.upgrade() {
                            events.set_live(true);
                            events.resync();
                        }
                    }
                    Err(err) => tracing::warn!(%err, "listening for job changes"),
                },
                Err(err) => tracing::warn!(%err, "connecting to listen for job changes"),
            }
            if listener.is_none() {
                tokio::time::sleep(Duration::from_secs(1)).await;
            }
            continue;
        };
        match heard.try_recv().await {
            Ok(Some(notice)) => {
                let Some(events) = events.upgrade() else {
                    return;
                };
                match serde_json::from_str::<Notice>(notice.payload()) {
                    Ok(Notice { job: Some(job), .. }) => events.changed(job),
                    Ok(Notice { id, job: None }) if events.followed(&id) => {
                        let sql = format!("SELECT {CHANGE_COLUMNS} FROM jobs WHERE id = $1");
                        match sqlx::query(&sql).bind(&id).fetch_optional(&pool).await {
                            Ok(Some(row)) => match job_from(&row) {
                                Ok(job) => events.changed(job),
                                Err(err) => tracing::warn!(%err, "reading a changed job"),
                            },
                            Ok(None) => {}
                            Err(err) => {
                                tracing::warn!(%err, "reading a changed job");
                                events.resync();
                            }
                        }
                    }
                    Ok(_) => {}
                    Err(err) => tracing::warn!(%err, "a job change notice that does not parse"),
                }
            }
            // The connection was lost; the next call makes it again.
            Ok(None) => {
                if let Some(events) = events.upgrade() {
                    events.resync();
                }
            }
            Err(err) => {
                tracing::warn!(%err, "hearing job changes");
                if let Some(events) = events.upgrade() {
                    events.set_live(false);
                }
                listener = None;
                tokio::time::sleep(Duration::from_secs(1)).await;
            }
        }
    }
}
