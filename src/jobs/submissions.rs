//! Submissions committed together: every job submitted to a replica while its last group was
//! being written goes into the next group, one transaction and one commit for all of them. A
//! commit waits for the log to reach the disk (an accepted job survives a power cut), and that
//! wait, not the statements, is what a submission costs; grouped, it is shared. Each submission
//! is still judged alone: the open-jobs cap counts the group's earlier jobs, and a repeated
//! `Idempotency-Key` is found whether its first use was committed before or is in the group.

use sqlx::pool::PoolConnection;
use sqlx::{Any, AnyConnection, AnyPool};
use tokio::sync::{mpsc, oneshot};

use super::model::{JobRecord, JobState, NewJob};
use super::store::StoreError;

/// Submissions in one group at most.
const GROUP: usize = 64;

/// Submissions waiting for their group, at most (a submitter past this waits to be queued).
const WAITING: usize = 1024;

/// A job to store, and where its answer goes.
pub struct Submission {
    /// The job's id.
    pub id: String,
    /// The job.
    pub job: NewJob,
    /// Its `Idempotency-Key` as stored (per owner) and its body's hash.
    pub key: Option<(String, String)>,
    /// When it was accepted, ms since the epoch.
    pub now: i64,
    /// Jobs open at most, this one included.
    pub max_open: usize,
    reply: Option<oneshot::Sender<Result<Stored, StoreError>>>,
}

/// What became of a submission.
#[derive(Debug)]
pub enum Stored {
    /// Stored, as this record.
    New(Box<JobRecord>),
    /// Not stored: the queue is full.
    Full,
    /// Not stored: its `Idempotency-Key` names a job already (committed, or earlier in its
    /// group); the caller reads that job.
    KeyTaken,
}

/// Where a replica's submissions go to be committed in groups.
#[derive(Debug, Clone)]
pub struct Submissions {
    queue: mpsc::Sender<Submission>,
}

impl Submissions {
    /// Starts the writer of `pool`'s groups; it stops when the last handle is dropped. With
    /// `keep`, it keeps its connection from one group to the next while submissions keep
    /// coming; without (a pool of one connection, SQLite's writer), it gives it back after each
    /// group, so that claims and answers get their turn.
    pub fn start(pool: AnyPool, keep: bool) -> Self {
        let (queue, waiting) = mpsc::channel(WAITING);
        tokio::spawn(write_groups(pool, waiting, keep));
        Self { queue }
    }

    /// Stores `submission` with the next group; what became of it once that group committed.
    pub async fn store(&self, mut submission: Submission) -> Result<Stored, StoreError> {
        let (reply, answer) = oneshot::channel();
        submission.reply = Some(reply);
        let stopped = || StoreError::Unavailable("the job store's writer stopped".into());
        self.queue.send(submission).await.map_err(|_| stopped())?;
        answer.await.map_err(|_| stopped())?
    }
}

impl Submission {
    /// A submission of `job` under `id`.
    pub fn new(
        id: &str,
        job: &NewJob,
        key: Option<(String, String)>,
        now: i64,
        max_open: usize,
    ) -> Self {
        Self {
            id: id.to_string(),
            job: job.clone(),
            key,
            now,
            max_open,
            reply: None,
        }
    }
}

/// Writes the waiting submissions a group at a time until every sender is gone. With `keep`
/// the connection is kept from one group to the next while submissions keep coming (a busy
/// replica's writer does not queue for a connection before each group, which under connection
/// pressure took most of a submission's time), and given back when none waits.
async fn write_groups(pool: AnyPool, mut waiting: mpsc::Receiver<Submission>, keep: bool) {
    let mut group = Vec::with_capacity(GROUP);
    let mut held: Option<PoolConnection<Any>> = None;
    while waiting.recv_many(&mut group, GROUP).await > 0 {
        let written = match held.take() {
            Some(conn) => Ok(conn),
            None => pool.acquire().await,
        };
        let written = match written {
            Ok(mut conn) => write_group(&mut conn, &group)
                .await
                .map(|stored| (conn, stored)),
            Err(err) => Err(err),
        };
        match written {
            Ok((conn, stored)) => {
                for (submission, stored) in group.drain(..).zip(stored) {
                    answer(submission, Ok(stored));
                }
                if keep && !waiting.is_empty() {
                    held = Some(conn);
                }
            }
            // The connection goes back to the pool (which finds it broken, if it is).
            Err(err) => {
                let message = err.to_string();
                for submission in group.drain(..) {
                    answer(submission, Err(StoreError::Unavailable(message.clone())));
                }
            }
        }
    }
}

fn answer(mut submission: Submission, stored: Result<Stored, StoreError>) {
    if let Some(reply) = submission.reply.take() {
        // A submitter that stopped waiting (its client went away) is not told.
        let _ = reply.send(stored);
    }
}

/// One group: every submission's rows in one transaction, then one commit.
async fn write_group(
    conn: &mut AnyConnection,
    group: &[Submission],
) -> Result<Vec<Stored>, sqlx::Error> {
    let mut tx = sqlx::Connection::begin(conn).await?;
    let mut stored = Vec::with_capacity(group.len());
    for submission in group {
        stored.push(write_one(&mut tx, submission).await?);
    }
    tx.commit().await?;
    Ok(stored)
}

/// One submission's rows: it counts itself in under the cap, then its job and tasks.
async fn write_one(conn: &mut AnyConnection, s: &Submission) -> Result<Stored, sqlx::Error> {
    // The cap exact under concurrency: a submission counts itself in by one statement that
    // locks the 'submitted' counter until its group commits, so groups (on PostgreSQL, of every
    // replica) pass it one at a time, each seeing the others' counts; the count of ended jobs it
    // reads is at most the true one (a job's end still committing is not seen yet), so the
    // number it finds open is never below the truth and the cap is never passed.
    let room = sqlx::query(
        "UPDATE job_counts SET n = n + 1 WHERE name = 'submitted' \
         AND n - (SELECT e.n FROM job_counts e WHERE e.name = 'ended') < $1",
    )
    .bind(s.max_open as i64)
    .execute(&mut *conn)
    .await?
    .rows_affected();
    if room == 0 {
        return Ok(Stored::Full);
    }
    let job = &s.job;
    let (key, hash) = s.key.clone().unzip();
    let points: i64 = job.tasks.iter().map(|t| t.points).sum();
    // A key taken is no error (which would end the group's transaction on PostgreSQL): the
    // insert does nothing, and the count is taken back.
    let inserted = sqlx::query(
        "INSERT INTO jobs (id, kind, request, state, created_ms, tasks_total, \
         idempotency_key, body_hash, owner, points_total) \
         VALUES ($1, $2, $3, 'queued', $4, $5, $6, $7, $8, $9) \
         ON CONFLICT (idempotency_key) DO NOTHING",
    )
    .bind(&s.id)
    .bind(&job.kind)
    .bind(job.request.to_string())
    .bind(s.now)
    .bind(job.tasks.len() as i64)
    .bind(key)
    .bind(hash)
    .bind(&job.owner)
    .bind(points)
    .execute(&mut *conn)
    .await?
    .rows_affected();
    if inserted == 0 {
        sqlx::query("UPDATE job_counts SET n = n - 1 WHERE name = 'submitted'")
            .execute(&mut *conn)
            .await?;
        return Ok(Stored::KeyTaken);
    }
    for (idx, task) in job.tasks.iter().enumerate() {
        sqlx::query(
            "INSERT INTO tasks (job_id, idx, created_ms, request, state, points) \
             VALUES ($1, $2, $3, $4, 'queued', $5)",
        )
        .bind(&s.id)
        .bind(idx as i64)
        .bind(s.now)
        .bind(task.request.to_string())
        .bind(task.points)
        .execute(&mut *conn)
        .await?;
    }
    // The job as stored (a worker may claim it the moment the group commits: the answer to
    // the submission is the job as accepted).
    Ok(Stored::New(Box::new(JobRecord {
        id: s.id.clone(),
        kind: job.kind.clone(),
        owner: job.owner.clone(),
        state: JobState::Queued,
        created_ms: s.now,
        started_ms: None,
        finished_ms: None,
        tasks_total: job.tasks.len() as i64,
        tasks_done: 0,
        points_total: points,
        points_done: 0,
        attempts: 0,
        progress: None,
        result: None,
        problem: None,
        cancel_requested: false,
        version: 0,
    })))
}
