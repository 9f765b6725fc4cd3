//! The job API against the real stores: each scenario runs on an SQLite file and on PostgreSQL
//! (a database of its own on the server `SDMC_TEST_POSTGRES_URL` names, which `scripts/test`
//! starts).

mod support;

use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::Router;
use sdmc_codesign::config::Settings;
use sdmc_codesign::http::{AppState, app, start_jobs};
use serde_json::{Value, json};
use support::{Reply, post_json, send_with};

/// A fresh SQLite store.
fn sqlite_url() -> String {
    let dir = std::env::temp_dir().join(format!(
        "sdmc-jobs-test-{}-{}",
        std::process::id(),
        sdmc_codesign::jobs::new_id().unwrap()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    format!("sqlite://{}/jobs.db", dir.display())
}

/// A fresh database on the test PostgreSQL server.
async fn postgres_url() -> String {
    let base = std::env::var("SDMC_TEST_POSTGRES_URL").expect(
        "SDMC_TEST_POSTGRES_URL is not set: run scripts/test, which starts a throwaway \
         PostgreSQL and sets it",
    );
    sqlx::any::install_default_drivers();
    let name = format!("t{}", sdmc_codesign::jobs::new_id().unwrap());
    let mut admin = <sqlx::AnyConnection as sqlx::Connection>::connect(&base)
        .await
        .unwrap();
    sqlx::query(&format!("CREATE DATABASE {name}"))
        .execute(&mut admin)
        .await
        .unwrap();
    let (server, _) = base.rsplit_once('/').unwrap();
    format!("{server}/{name}")
}

/// The service on `url` with its job workers started, once its store is open.
async fn service(url: String, settings: Settings) -> Router {
    let state = AppState::new(Settings {
        database_url: Some(url),
        ..settings
    });
    start_jobs(&state).unwrap();
    let app = app(state);
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let ready = get(&app, "/readyz").await;
        if ready.body["database"] == "ok" {
            return app;
        }
        assert!(
            Instant::now() < deadline,
            "the store did not open: {}",
            ready.text
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

async fn get(app: &Router, path: &str) -> Reply {
    send_with(app.clone(), "GET", path, &[], Vec::new()).await
}

async fn submit(app: &Router, kind: &str, request: &Value) -> Reply {
    post_json(
        app.clone(),
        "/v1/jobs",
        &json!({"kind": kind, "request": request}),
    )
    .await
}

/// Polls the job until it ends.
async fn finished(app: &Router, id: &str) -> Value {
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let job = get(app, &format!("/v1/jobs/{id}")).await.body;
        if ["succeeded", "failed", "cancelled"].contains(&job["state"].as_str().unwrap()) {
            return job;
        }
        assert!(Instant::now() < deadline, "the job did not end: {job}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// `value` without its timings, which differ from run to run.
fn untimed(value: &Value) -> Value {
    match value {
        Value::Object(map) => Value::Object(
            map.iter()
                .filter(|(k, _)| k.as_str() != "elapsed_ms")
                .map(|(k, v)| (k.clone(), untimed(v)))
                .collect(),
        ),
        Value::Array(items) => Value::Array(items.iter().map(untimed).collect()),
        other => other.clone(),
    }
}

/// A simulation that runs for minutes unless cancelled.
fn long_simulation() -> Value {
    let mut body = support::example("simulate-batch-reactor.json");
    body["runs"] = json!(1000);
    body["horizon_s"] = json!(500.0);
    body
}

fn golden_request(name: &str) -> Value {
    let text = std::fs::read_to_string(format!("tests/golden/{name}.json")).unwrap();
    serde_json::from_str::<Value>(&text).unwrap()["request"]["body"].clone()
}

macro_rules! on_both_stores {
    ($($scenario:ident),* $(,)?) => {
        mod sqlite {
            $(
                #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
                async fn $scenario() {
                    super::$scenario(super::sqlite_url()).await;
                }
            )*
        }
        mod postgres {
            $(
                #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
                async fn $scenario() {
                    super::$scenario(super::postgres_url().await).await;
                }
            )*
        }
    };
}

on_both_stores!(
    a_codesign_job_answers_as_its_route,
    a_sweep_is_split_into_points_and_joined,
    a_bad_request_is_refused_before_it_is_queued,
    an_idempotency_key_returns_the_same_job,
    a_cancelled_simulation_stops_and_keeps_its_runs,
    a_full_queue_answers_503_and_a_large_body_413,
    events_stream_every_change_and_resume_after_the_last_seen,
    listing_pages_with_a_cursor_and_filters_by_state,
    prefer_respond_async_makes_a_job,
    ended_jobs_expire_after_their_ttl,
    an_unmet_requirement_fails_the_job_and_keeps_the_answer,
    a_sweep_job_is_judged_whole_by_its_requirement,
    a_job_belongs_to_the_token_that_submitted_it,
    a_job_whose_tasks_have_all_ended_always_ends,
    the_open_jobs_cap_is_exact_under_concurrent_submissions,
    one_key_submitted_at_once_stores_one_job,
    every_change_is_pushed_to_the_jobs_followers_in_order,
    a_jobs_result_is_drawn_and_tabled_from_its_stored_answer,
    tasks_are_claimed_and_answered_in_batches,
    answers_written_at_once_are_all_recorded,
);

/// `GET links.result` in each form: JSON is the job's `result`, CSV and SVG are what the
/// synchronous route answers, byte for byte, with its `plot`, `series` and `layout`; a job
/// without a result is a 409, a JSON-only kind a 406 for CSV.
async fn a_jobs_result_is_drawn_and_tabled_from_its_stored_answer(url: String) {
    let app = service(url, Settings::default()).await;
    let sweep = golden_request("sweep-fading");
    let id = submit(&app, "sweep", &sweep).await.body["id"]
        .as_str()
        .unwrap()
        .to_string();
    let job = finished(&app, &id).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["links"]["result"], format!("/v1/jobs/{id}/result"));
    let json = get(&app, &format!("/v1/jobs/{id}/result")).await;
    assert_eq!(json.status, 200, "{}", json.text);
    assert_eq!(json.body, job["result"]);
    let body = serde_json::to_vec(&sweep).unwrap();
    for (query, accept) in [
        ("", "text/csv"),
        ("?layout=long", "text/csv"),
        ("", "image/svg+xml"),
        ("?plot=policy", "image/svg+xml"),
        ("?plot=mati&series=separation", "image/svg+xml"),
    ] {
        let headers = [("accept", accept), ("content-type", "application/json")];
        let route = send_with(
            app.clone(),
            "POST",
            &format!("/v1/sweep{query}"),
            &headers,
            body.clone(),
        )
        .await;
        assert_eq!(route.status, 200, "{query} {accept}: {}", route.text);
        let path = format!("/v1/jobs/{id}/result{query}");
        let stored = send_with(app.clone(), "GET", &path, &[("accept", accept)], vec![]).await;
        assert_eq!(stored.status, 200, "{path} {accept}: {}", stored.text);
        assert_eq!(
            stored.headers["content-type"], route.headers["content-type"],
            "{path}"
        );
        assert!(
            stored.text == route.text,
            "{path} {accept} differs from the route's"
        );
    }
    let path = format!("/v1/jobs/{id}/result?layout=tall");
    let bad = send_with(app.clone(), "GET", &path, &[("accept", "text/csv")], vec![]).await;
    assert_eq!(bad.status, 422, "{}", bad.text);
    assert_eq!(bad.body["field"], "layout");

    // A co-design is JSON only.
    let codesign = submit(&app, "codesign", &support::worked_instance()).await;
    let codesign = codesign.body["id"].as_str().unwrap().to_string();
    let job = finished(&app, &codesign).await;
    let path = format!("/v1/jobs/{codesign}/result");
    let csv = send_with(app.clone(), "GET", &path, &[("accept", "text/csv")], vec![]).await;
    assert_eq!(csv.status, 406, "{}", csv.text);
    let result = get(&app, &path).await.body;
    assert_eq!(result, job["result"]);
    // The worked instance's optimum (mathematics section 8), to the search's gap.
    let cost = result["cost"].as_f64().unwrap();
    assert!((cost - 1.5023279410689205).abs() < 1e-6, "{cost}");

    // A job that runs has no result yet: 409, with what to do.
    let running = submit(&app, "simulate", &long_simulation()).await;
    let running = running.body["id"].as_str().unwrap().to_string();
    let early = get(&app, &format!("/v1/jobs/{running}/result")).await;
    assert_eq!(early.status, 409, "{}", early.text);
    assert_eq!(
        early.body["type"],
        "urn:sdmc-codesign:problem:job-has-no-result"
    );
    let state = early.body["detail"].as_str().unwrap();
    assert!(
        state
            == format!(
                "job {running} is queued: its result comes when it ends; follow /v1/jobs/{running}/events until then"
            )
            || state
                == format!(
                    "job {running} is running: its result comes when it ends; follow /v1/jobs/{running}/events until then"
                ),
        "{state}"
    );
    send_with(
        app.clone(),
        "DELETE",
        &format!("/v1/jobs/{running}"),
        &[],
        vec![],
    )
    .await;
    // A sweep cancelled at once: its result holds the points computed, and its progress counts
    // those, not the points that never ran.
    let mut long = golden_request("sweep-fading");
    long["sweep"]["steps"] = json!(10_000);
    long["sweep"]["methods"] = json!(["exact"]);
    let long = submit(&app, "sweep", &long).await.body["id"]
        .as_str()
        .unwrap()
        .to_string();
    send_with(
        app.clone(),
        "DELETE",
        &format!("/v1/jobs/{long}"),
        &[],
        vec![],
    )
    .await;
    let job = finished(&app, &long).await;
    assert_eq!(job["state"], "cancelled", "{job}");
    let done = job["progress"]["points_done"].as_i64().unwrap_or(0);
    assert!(done < 10_000, "{job}");
    let result = get(&app, &format!("/v1/jobs/{long}/result")).await;
    if result.status == 200 {
        let computed = result.body["points"].as_array().unwrap().len() as i64;
        assert_eq!(done, computed, "points done, and points in the result");
    } else {
        // Cancelled before any task ran: nothing was found.
        assert_eq!(result.status, 409, "{}", result.text);
        assert_eq!(done, 0);
    }
    let missing = get(&app, &format!("/v1/jobs/{}/result", "0".repeat(32))).await;
    assert_eq!(missing.status, 404, "{}", missing.text);
}

/// Twenty submissions at once against a cap of five: exactly five are stored, the others are
/// refused as a full queue (the count and the insert were two statements, so a burst got past).
async fn the_open_jobs_cap_is_exact_under_concurrent_submissions(url: String) {
    use sdmc_codesign::jobs::{Store, StoreError, TaskOutcome};
    // Two replicas' stores on one database, each committing its submissions in groups.
    let stores = [
        Store::open(&url).await.unwrap(),
        Store::open(&url).await.unwrap(),
    ];
    let job = one_task_job();
    let submit_all = |first: usize, count: usize| {
        let handles: Vec<_> = (first..first + count)
            .map(|i| {
                let (store, job) = (stores[i % 2].clone(), job.clone());
                tokio::spawn(async move { store.submit(&format!("j{i}"), &job, 5).await })
            })
            .collect();
        async move {
            let (mut stored, mut full) = (0, 0);
            for handle in handles {
                match handle.await.unwrap() {
                    Ok(_) => stored += 1,
                    Err(StoreError::Full(5)) => full += 1,
                    Err(other) => panic!("{other}"),
                }
            }
            (stored, full)
        }
    };
    assert_eq!(submit_all(0, 20).await, (5, 15));
    // A job's end makes room for exactly one more.
    let lease = Duration::from_secs(30);
    let task = stores[0].claim("r1", lease, 3).await.unwrap().unwrap();
    let answer = TaskOutcome::Succeeded(json!({"cost": 1.5}));
    assert!(
        stores[0]
            .complete(&task, "r1", &answer, None)
            .await
            .unwrap()
    );
    assert_eq!(submit_all(20, 10).await, (1, 9));
}

/// Submissions with one `Idempotency-Key` and body at once, through two replicas, committed in
/// the same groups or in others: one job is stored, and every submission answers with it.
async fn one_key_submitted_at_once_stores_one_job(url: String) {
    use sdmc_codesign::jobs::Store;
    let stores = [
        Store::open(&url).await.unwrap(),
        Store::open(&url).await.unwrap(),
    ];
    let mut job = one_task_job();
    job.idempotency = Some(("plan-7".into(), "hash-a".into()));
    let handles: Vec<_> = (0..16)
        .map(|i| {
            let (store, job) = (stores[i % 2].clone(), job.clone());
            tokio::spawn(async move { store.submit(&format!("k{i}"), &job, 100).await })
        })
        .collect();
    let mut answers = Vec::new();
    for handle in handles {
        answers.push(handle.await.unwrap().unwrap());
    }
    let created: Vec<_> = answers.iter().filter(|(_, created)| *created).collect();
    assert_eq!(created.len(), 1);
    let id = &created[0].0.id;
    assert!(answers.iter().all(|(job, _)| &job.id == id));
    let page = stores[0].list("", None, 100, None).await.unwrap();
    assert_eq!(page.jobs.len(), 1);
    // The same key with another body is refused.
    job.idempotency = Some(("plan-7".into(), "hash-b".into()));
    assert!(matches!(
        stores[1].submit("k99", &job, 100).await,
        Err(sdmc_codesign::jobs::StoreError::KeyReused)
    ));
}

/// Every change a store makes reaches the job's followers, in order and none skipped, however
/// fast the changes come: on the replica that made them and (PostgreSQL) on another replica
/// sharing the database, each with the job as it then stood and without its result.
async fn every_change_is_pushed_to_the_jobs_followers_in_order(url: String) {
    use sdmc_codesign::jobs::events::JobChange;
    use sdmc_codesign::jobs::{JobState, Store, TaskOutcome};
    let store = Store::open(&url).await.unwrap();
    let mut stores = vec![store.clone()];
    if url.starts_with("postgres") {
        stores.push(Store::open(&url).await.unwrap());
    }
    let started = std::time::Instant::now();
    while !stores.iter().all(|s| s.events().live()) {
        assert!(started.elapsed() < Duration::from_secs(10), "no listener");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    store.submit("f", &one_task_job(), 10).await.unwrap();
    let mut followers: Vec<_> = stores.iter().map(|s| s.events().follow("f")).collect();
    let lease = Duration::from_secs(30);
    let task = store.claim("r1", lease, 3).await.unwrap().unwrap();
    let progress = json!({"kind": "runs", "runs_done": 3, "runs": 8, "elapsed_ms": 1.0});
    store
        .renew(&task, "r1", lease, Some(&progress))
        .await
        .unwrap();
    let answer = TaskOutcome::Succeeded(json!({"cost": 1.5}));
    assert!(store.complete(&task, "r1", &answer, None).await.unwrap());
    for follower in &mut followers {
        let mut heard: Vec<(JobState, i64, i64, Option<Value>)> = Vec::new();
        while heard
            .last()
            .is_none_or(|(state, ..)| *state != JobState::Succeeded)
        {
            let change = tokio::time::timeout(Duration::from_secs(10), follower.next())
                .await
                .expect("a change within 10 s");
            match change {
                JobChange::Changed(job) => {
                    assert_eq!(job.result, None);
                    heard.push((job.state, job.version, job.tasks_done, job.progress.clone()));
                }
                JobChange::Resync => panic!("nothing was missed"),
            }
        }
        let running = Some(progress.clone());
        assert_eq!(
            heard,
            [
                (JobState::Running, 1, 0, None),
                (JobState::Running, 2, 0, running.clone()),
                (JobState::Running, 3, 1, running.clone()),
                (JobState::Succeeded, 4, 1, running),
            ]
        );
    }
    assert_eq!(store.get("f").await.unwrap().unwrap().version, 4);
}

/// The ended jobs' counter, read from the database.
async fn ended_count(url: &str) -> i64 {
    use sqlx::Row;
    let mut db = <sqlx::AnyConnection as sqlx::Connection>::connect(url)
        .await
        .unwrap();
    sqlx::query("SELECT n FROM job_counts WHERE name = 'ended'")
        .fetch_one(&mut db)
        .await
        .unwrap()
        .try_get("n")
        .unwrap()
}

/// A batch claim takes the oldest queued tasks in claim order and starts each job once; a task
/// given back is queued again with its attempt taken back; one group of answers records each
/// held answer (a repeat counts as written, another holder's is dropped), ends a job of two
/// tasks answered in the same group, and counts every ended job once.
async fn tasks_are_claimed_and_answered_in_batches(url: String) {
    use sdmc_codesign::jobs::{Answer, JobState, Merge, NewTask, Store, TaskOutcome};
    let count: Arc<Merge> =
        Arc::new(|_, _, outcomes| Some(TaskOutcome::Succeeded(json!({"tasks": outcomes.len()}))));
    let store = Store::open(&url).await.unwrap().with_merge(count);
    for id in ["a", "b", "c"] {
        store.submit(id, &one_task_job(), 10).await.unwrap();
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    let mut two = one_task_job();
    two.tasks = vec![NewTask::single(json!({})), NewTask::single(json!({}))];
    store.submit("d", &two, 10).await.unwrap();
    let lease = Duration::from_secs(30);
    let names = |tasks: &[sdmc_codesign::jobs::Claimed]| -> Vec<(String, i64)> {
        tasks.iter().map(|t| (t.job_id.clone(), t.idx)).collect()
    };
    let first = store.claim_many("r1", lease, 3, 4).await.unwrap();
    assert_eq!(
        names(&first),
        [
            ("a".into(), 0),
            ("b".into(), 0),
            ("c".into(), 0),
            ("d".into(), 0)
        ]
    );
    for id in ["a", "b", "c", "d"] {
        let job = store.get(id).await.unwrap().unwrap();
        assert_eq!(
            (job.state, job.version, job.attempts),
            (JobState::Running, 1, 1)
        );
    }
    assert_eq!(store.unclaim(&first[2..3], "r1").await.unwrap(), 1);
    assert_eq!(store.unclaim(&first[2..3], "r1").await.unwrap(), 0);
    assert_eq!(store.get("c").await.unwrap().unwrap().attempts, 0);
    let second = store.claim_many("r1", lease, 3, 10).await.unwrap();
    assert_eq!(names(&second), [("c".into(), 0), ("d".into(), 1)]);
    assert!(
        store
            .claim_many("r1", lease, 3, 10)
            .await
            .unwrap()
            .is_empty()
    );

    let answer = |task: &sdmc_codesign::jobs::Claimed, owner: &str, cost: f64| Answer {
        task: task.clone(),
        owner: owner.into(),
        outcome: TaskOutcome::Succeeded(json!({"cost": cost})),
        progress: None,
    };
    let group = vec![
        answer(&first[0], "r2", 1.0),
        answer(&first[1], "r1", 2.0),
        answer(&first[1], "r1", 2.0),
        answer(&first[3], "r1", 4.0),
        answer(&second[0], "r1", 3.0),
        answer(&second[1], "r1", 5.0),
    ];
    let recorded: Vec<bool> = store
        .complete_all(group)
        .await
        .into_iter()
        .map(Result::unwrap)
        .collect();
    assert_eq!(recorded, [false, true, true, true, true, true]);
    assert_eq!(ended_count(&url).await, 3);
    let a = store.get("a").await.unwrap().unwrap();
    assert_eq!((a.state, a.tasks_done), (JobState::Running, 0));
    for (id, tasks) in [("b", 1), ("c", 1), ("d", 2)] {
        let job = store.get(id).await.unwrap().unwrap();
        assert_eq!(
            (job.state, job.tasks_done),
            (JobState::Succeeded, tasks),
            "{id}"
        );
        assert_eq!(job.result, Some(json!({"tasks": tasks})), "{id}");
    }
    assert_eq!(store.get("c").await.unwrap().unwrap().attempts, 1);
    assert!(
        store
            .complete(&first[0], "r1", &TaskOutcome::Succeeded(json!({})), None)
            .await
            .unwrap()
    );
    assert_eq!(
        store.get("a").await.unwrap().unwrap().state,
        JobState::Succeeded
    );
    assert_eq!(ended_count(&url).await, 4);
}

/// Forty answers written at once from as many tasks: each is recorded, in groups, and every
/// job ends, counted once.
async fn answers_written_at_once_are_all_recorded(url: String) {
    use sdmc_codesign::jobs::{JobState, Store, TaskOutcome};
    let store = Store::open(&url).await.unwrap();
    for i in 0..40 {
        store
            .submit(&format!("j{i:02}"), &one_task_job(), 100)
            .await
            .unwrap();
    }
    let tasks = store
        .claim_many("r1", Duration::from_secs(30), 3, 64)
        .await
        .unwrap();
    assert_eq!(tasks.len(), 40);
    let mut writers = tokio::task::JoinSet::new();
    for task in tasks {
        let store = store.clone();
        writers.spawn(async move {
            let answer = TaskOutcome::Succeeded(json!({"job": task.job_id}));
            store.complete(&task, "r1", &answer, None).await.unwrap()
        });
    }
    while let Some(recorded) = writers.join_next().await {
        assert!(recorded.unwrap());
    }
    for i in 0..40 {
        let id = format!("j{i:02}");
        let job = store.get(&id).await.unwrap().unwrap();
        assert_eq!(job.state, JobState::Succeeded, "{id}");
        assert_eq!(job.result, Some(json!({"job": id})));
    }
    assert_eq!(ended_count(&url).await, 40);
}

/// A job of one task, as the store-level scenarios submit it.
fn one_task_job() -> sdmc_codesign::jobs::NewJob {
    sdmc_codesign::jobs::NewJob {
        kind: "codesign".into(),
        request: json!({}),
        tasks: vec![sdmc_codesign::jobs::NewTask::single(json!({}))],
        idempotency: None,
        owner: String::new(),
    }
}

/// A task's answer and its job's count of ended tasks are one write, and a job whose tasks have
/// all ended ends: an answer recorded twice (a retry after a reply lost on a commit that went
/// through) counts once and the job ends; another replica's answer to a task it does not hold
/// is dropped; a job left open by a replica that stopped between its last task's answer and the
/// job's end is ended by the sweep every replica runs, and so is one whose task's replica kept
/// dying.
async fn a_job_whose_tasks_have_all_ended_always_ends(url: String) {
    use sdmc_codesign::jobs::{JobState, Store, TaskOutcome};
    let store = Store::open(&url).await.unwrap();
    let job = one_task_job();
    let lease = Duration::from_secs(30);
    store.submit("a", &job, 10).await.unwrap();
    let task = store.claim("r1", lease, 3).await.unwrap().unwrap();
    let answer = TaskOutcome::Succeeded(json!({"cost": 1.5}));
    assert!(!store.complete(&task, "r2", &answer, None).await.unwrap());
    assert!(store.complete(&task, "r1", &answer, None).await.unwrap());
    assert!(store.complete(&task, "r1", &answer, None).await.unwrap());
    let a = store.get("a").await.unwrap().unwrap();
    assert_eq!((a.state, a.tasks_done), (JobState::Succeeded, 1));
    assert_eq!(a.result, Some(json!({"cost": 1.5})));

    store.submit("b", &job, 10).await.unwrap();
    let task = store.claim("r1", lease, 3).await.unwrap().unwrap();
    assert_eq!(task.job_id, "b");
    assert!(store.finish_ended().await.unwrap().is_empty());
    // What the replica's committed answer leaves when it stops before ending the job.
    let mut db = <sqlx::AnyConnection as sqlx::Connection>::connect(&url)
        .await
        .unwrap();
    for sql in [
        "UPDATE tasks SET state = 'succeeded', result = '{\"cost\": 2.5}' WHERE job_id = 'b'",
        "UPDATE jobs SET tasks_done = 1 WHERE id = 'b'",
    ] {
        sqlx::query(sql).execute(&mut db).await.unwrap();
    }
    assert_eq!(
        store.get("b").await.unwrap().unwrap().state,
        JobState::Running
    );
    assert_eq!(store.finish_ended().await.unwrap(), ["b"]);
    let b = store.get("b").await.unwrap().unwrap();
    assert_eq!(b.state, JobState::Succeeded);
    assert_eq!(b.result, Some(json!({"cost": 2.5})));
    assert!(store.finish_ended().await.unwrap().is_empty());

    // A task whose replica stopped renewing its lease, as often as it may be claimed: the sweep
    // fails it and ends its job with the problem.
    store.submit("c", &job, 10).await.unwrap();
    store.claim("r1", Duration::ZERO, 1).await.unwrap().unwrap();
    tokio::time::sleep(Duration::from_millis(5)).await;
    assert_eq!(store.fail_abandoned(1).await.unwrap(), 1);
    assert_eq!(store.finish_ended().await.unwrap(), ["c"]);
    let c = store.get("c").await.unwrap().unwrap();
    assert_eq!(c.state, JobState::Failed);
    assert_eq!(c.problem.unwrap()["title"], "Task abandoned");
}

async fn a_codesign_job_answers_as_its_route(url: String) {
    let app = service(url, Settings::default()).await;
    let body = support::worked_instance();
    let sync = post_json(app.clone(), "/v1/codesign", &body).await;
    let accepted = submit(&app, "codesign", &body).await;
    assert_eq!(accepted.status, 202, "{}", accepted.text);
    let id = accepted.body["id"].as_str().unwrap().to_string();
    assert_eq!(id.len(), 32);
    assert_eq!(accepted.headers["location"], format!("/v1/jobs/{id}"));
    assert_eq!(accepted.body["state"], "queued");
    let job = finished(&app, &id).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["attempts"], 1);
    assert_eq!(job["tasks"], json!({"total": 1, "done": 1}));
    assert_eq!(untimed(&job["result"]), untimed(&sync.body));
    // The search's last report: its nodes, and a gap within the request's.
    assert_eq!(job["progress"]["kind"], "search");
    assert!(job["progress"]["nodes"].as_u64().unwrap() >= 1, "{job}");
    assert!(job["progress"]["gap"].as_f64().unwrap() <= 1e-6, "{job}");
    assert!(job["finished_at"].as_str().unwrap() >= job["started_at"].as_str().unwrap());
}

async fn a_sweep_is_split_into_points_and_joined(url: String) {
    let app = service(url, Settings::default()).await;
    let fading = golden_request("sweep-fading");
    // A grid of 5 x 8 and a line of 300 values: chunks of ceil(40 / 16) = 3 points, cut inside
    // the inner axis (5 rows of 3 + 3 + 2), and of min(256 / 2 series, ceil(300 / 16)) = 19.
    let mut grid = golden_request("sweep-grid-lp");
    grid["sweep"]["parameters"][0]["values"] = json!([0.86, 0.87, 0.88, 0.89, 0.9]);
    grid["sweep"]["parameters"][1]["values"] = json!([0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5]);
    let mut line = fading.clone();
    line["sweep"]["steps"] = json!(300);
    for (body, points, tasks) in [(fading, 7, 7), (grid, 40, 15), (line, 300, 16)] {
        let sync = post_json(app.clone(), "/v1/sweep", &body).await;
        assert_eq!(sync.status, 200, "{}", sync.body);
        assert_eq!(sync.body["points"].as_array().unwrap().len(), points);
        let accepted = submit(&app, "sweep", &body).await;
        assert_eq!(accepted.status, 202, "{}", accepted.body);
        assert_eq!(accepted.body["tasks"]["total"], tasks, "{}", accepted.body);
        let job = finished(&app, accepted.body["id"].as_str().unwrap()).await;
        assert_eq!(job["state"], "succeeded", "{job}");
        assert_eq!(job["tasks"], json!({"total": tasks, "done": tasks}));
        assert_eq!(
            job["progress"],
            json!({"kind": "points", "points_done": points, "points": points})
        );
        assert_eq!(untimed(&job["result"]), untimed(&sync.body));
    }
}

async fn a_bad_request_is_refused_before_it_is_queued(url: String) {
    let app = service(url, Settings::default()).await;
    let mut body = support::worked_instance();
    body["stability"]["lambda_bar"] = json!(-1.0);
    let refused = submit(&app, "codesign", &body).await;
    assert_eq!(refused.status, 422);
    assert_eq!(refused.body["field"], "request.stability.lambda_bar");
    let unknown = submit(&app, "solve", &body).await;
    assert_eq!(unknown.status, 422);
    assert_eq!(unknown.body["field"], "kind");
    let mut sweep = golden_request("sweep-fading");
    sweep["sweep"]["values"] = json!([0.5, -3.0]);
    let bad_point = submit(&app, "sweep", &sweep).await;
    assert_eq!(bad_point.status, 422, "{}", bad_point.text);
    assert!(
        bad_point.body["field"]
            .as_str()
            .unwrap()
            .starts_with("request.sweep"),
        "{}",
        bad_point.text
    );
    let page = get(&app, "/v1/jobs").await;
    assert_eq!(page.body["jobs"], json!([]));
}

async fn an_idempotency_key_returns_the_same_job(url: String) {
    let app = service(url, Settings::default()).await;
    let body = json!({"kind": "codesign", "request": support::worked_instance()});
    let send = |body: Value| {
        let app = app.clone();
        async move {
            send_with(
                app,
                "POST",
                "/v1/jobs",
                &[
                    ("content-type", "application/json"),
                    ("idempotency-key", "plan-42"),
                ],
                serde_json::to_vec(&body).unwrap(),
            )
            .await
        }
    };
    let first = send(body.clone()).await;
    assert_eq!(first.status, 202);
    let again = send(body.clone()).await;
    assert_eq!(again.status, 200);
    assert_eq!(again.body["id"], first.body["id"]);
    let mut other = body.clone();
    other["request"]["stability"]["lambda_bar"] = json!(0.7);
    let reused = send(other).await;
    assert_eq!(reused.status, 422);
    assert_eq!(reused.body["field"], "Idempotency-Key");
    assert_eq!(
        get(&app, "/v1/jobs").await.body["jobs"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
}

async fn a_cancelled_simulation_stops_and_keeps_its_runs(url: String) {
    let app = service(url, Settings::default()).await;
    let accepted = submit(&app, "simulate", &long_simulation()).await;
    assert_eq!(accepted.status, 202, "{}", accepted.text);
    let id = accepted.body["id"].as_str().unwrap().to_string();
    // Progress arrives while it runs.
    let deadline = Instant::now() + Duration::from_secs(60);
    let running = loop {
        let job = get(&app, &format!("/v1/jobs/{id}")).await.body;
        if job["progress"]["kind"] == "runs" {
            break job;
        }
        assert!(Instant::now() < deadline, "no progress: {job}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    };
    assert_eq!(running["state"], "running");
    assert_eq!(running["progress"]["runs"], 1000);
    let asked = Instant::now();
    let cancelled = send_with(
        app.clone(),
        "DELETE",
        &format!("/v1/jobs/{id}"),
        &[],
        vec![],
    )
    .await;
    assert_eq!(cancelled.status, 200);
    assert_eq!(cancelled.body["cancel_requested"], true);
    let job = finished(&app, &id).await;
    let latency = asked.elapsed();
    assert_eq!(job["state"], "cancelled", "{job}");
    // What ran is kept: the simulation's answer over the runs done. (The 100 ms bound is
    // checked on the release build by tests/jobs/fault.py; this debug build is slower.)
    let result = &job["result"];
    assert!(result.is_object(), "{job}");
    assert!(latency < Duration::from_secs(2), "{latency:?}");
    let again = send_with(
        app.clone(),
        "DELETE",
        &format!("/v1/jobs/{id}"),
        &[],
        vec![],
    )
    .await;
    assert_eq!(again.body["state"], "cancelled");
    let missing = send_with(
        app.clone(),
        "DELETE",
        "/v1/jobs/00000000000000000000000000000000",
        &[],
        vec![],
    )
    .await;
    assert_eq!(missing.status, 404);
    assert_eq!(
        missing.body["type"],
        "urn:sdmc-codesign:problem:job-not-found"
    );
}

async fn a_full_queue_answers_503_and_a_large_body_413(url: String) {
    let settings = Settings {
        max_open_jobs: 1,
        body_limit_bytes: 64 * 1024,
        ..Settings::default()
    };
    let app = service(url, settings).await;
    let first = submit(&app, "simulate", &long_simulation()).await;
    assert_eq!(first.status, 202);
    let second = submit(&app, "codesign", &support::worked_instance()).await;
    assert_eq!(second.status, 503);
    assert_eq!(second.headers["retry-after"], "5");
    assert_eq!(
        second.body["type"],
        "urn:sdmc-codesign:problem:job-queue-full"
    );
    let id = first.body["id"].as_str().unwrap();
    send_with(
        app.clone(),
        "DELETE",
        &format!("/v1/jobs/{id}"),
        &[],
        vec![],
    )
    .await;
    finished(&app, id).await;
    let third = submit(&app, "codesign", &support::worked_instance()).await;
    assert_eq!(third.status, 202);
    let mut big = support::worked_instance();
    big["pad"] = json!("x".repeat(70 * 1024));
    let too_big = submit(&app, "codesign", &big).await;
    assert_eq!(too_big.status, 413);
}

/// The events of a text/event-stream body: `(id, event, data)`.
fn events(text: &str) -> Vec<(i64, String, Value)> {
    text.split("\n\n")
        .filter(|block| block.contains("data:"))
        .map(|block| {
            let field = |name: &str| {
                block
                    .lines()
                    .find_map(|l| l.strip_prefix(name))
                    .map(|v| v.trim().to_string())
                    .unwrap_or_default()
            };
            (
                field("id:").parse().unwrap(),
                field("event:"),
                serde_json::from_str(&field("data:")).unwrap(),
            )
        })
        .collect()
}

async fn events_stream_every_change_and_resume_after_the_last_seen(url: String) {
    let app = service(url, Settings::default()).await;
    let accepted = submit(&app, "sweep", &golden_request("sweep-fading")).await;
    let id = accepted.body["id"].as_str().unwrap().to_string();
    let stream = get(&app, &format!("/v1/jobs/{id}/events")).await;
    assert_eq!(stream.status, 200);
    assert!(
        stream.headers["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/event-stream")
    );
    let seen = events(&stream.text);
    assert!(!seen.is_empty(), "{}", stream.text);
    assert!(seen.windows(2).all(|w| w[0].0 < w[1].0), "{}", stream.text);
    let (last_id, last_event, last_data) = seen.last().unwrap();
    assert_eq!(last_event, "succeeded");
    assert_eq!(last_data["state"], "succeeded");
    // The events carry the job without its result, which is one GET of `links.self` (or of
    // `links.result`) away.
    assert!(seen.iter().all(|(.., data)| data.get("result").is_none()));
    let link = last_data["links"]["self"].as_str().unwrap();
    assert_eq!(link, format!("/v1/jobs/{id}"));
    assert!(get(&app, link).await.body["result"]["points"].is_array());
    // Resuming after the last event seen: nothing has changed since, and the job has ended.
    let resumed = send_with(
        app.clone(),
        "GET",
        &format!("/v1/jobs/{id}/events"),
        &[("last-event-id", &last_id.to_string())],
        vec![],
    )
    .await;
    assert_eq!(events(&resumed.text), vec![]);
    // Resuming from before it: the job as it stands.
    let earlier = send_with(
        app.clone(),
        "GET",
        &format!("/v1/jobs/{id}/events"),
        &[("last-event-id", "0")],
        vec![],
    )
    .await;
    let replayed = events(&earlier.text);
    assert_eq!(replayed.len(), 1);
    assert_eq!(replayed[0].0, *last_id);
}

async fn listing_pages_with_a_cursor_and_filters_by_state(url: String) {
    let app = service(url, Settings::default()).await;
    let mut ids = Vec::new();
    for lambda_bar in [0.6, 0.64, 0.7] {
        let mut body = support::worked_instance();
        body["stability"]["lambda_bar"] = json!(lambda_bar);
        let id = submit(&app, "codesign", &body).await.body["id"]
            .as_str()
            .unwrap()
            .to_string();
        finished(&app, &id).await;
        ids.push(id);
    }
    let first = get(&app, "/v1/jobs?limit=2").await;
    let listed: Vec<&str> = first.body["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["id"].as_str().unwrap())
        .collect();
    assert_eq!(listed, [ids[0].as_str(), ids[1].as_str()]);
    let cursor = first.body["next_cursor"].as_str().unwrap();
    let second = get(&app, &format!("/v1/jobs?limit=2&cursor={cursor}")).await;
    assert_eq!(second.body["jobs"][0]["id"], ids[2]);
    assert_eq!(second.body["next_cursor"], Value::Null);
    let succeeded = get(&app, "/v1/jobs?state=succeeded").await;
    assert_eq!(succeeded.body["jobs"].as_array().unwrap().len(), 3);
    let queued = get(&app, "/v1/jobs?state=queued").await;
    assert_eq!(queued.body["jobs"], json!([]));
    for (query, field) in [
        ("state=done", "state"),
        ("limit=101", "limit"),
        ("cursor=x", "cursor"),
        ("state=queued&state=failed", "state"),
    ] {
        let bad = get(&app, &format!("/v1/jobs?{query}")).await;
        assert_eq!(bad.status, 422, "{query}");
        assert_eq!(bad.body["field"], field, "{query}");
    }
}

async fn prefer_respond_async_makes_a_job(url: String) {
    let app = service(url, Settings::default()).await;
    let body = support::worked_instance();
    let reply = send_with(
        app.clone(),
        "POST",
        "/v1/codesign",
        &[
            ("content-type", "application/json"),
            ("prefer", "respond-async, wait=0"),
        ],
        serde_json::to_vec(&body).unwrap(),
    )
    .await;
    assert_eq!(reply.status, 202, "{}", reply.text);
    assert_eq!(reply.headers["preference-applied"], "respond-async");
    assert_eq!(reply.body["kind"], "codesign");
    let job = finished(&app, reply.body["id"].as_str().unwrap()).await;
    assert_eq!(job["state"], "succeeded");
    assert_eq!(job["result"]["status"], "optimal");
    // A bad body is refused as the route refuses it, field names unprefixed.
    let mut bad = body.clone();
    bad["stability"]["lambda_bar"] = json!(-1.0);
    let refused = send_with(
        app.clone(),
        "POST",
        "/v1/codesign",
        &[
            ("content-type", "application/json"),
            ("prefer", "respond-async"),
        ],
        serde_json::to_vec(&bad).unwrap(),
    )
    .await;
    assert_eq!(refused.status, 422);
    assert_eq!(refused.body["field"], "stability.lambda_bar");
    // The media types the route takes, the route's answer to one it does not.
    for (content_type, status) in [
        ("Application/JSON", 202),
        ("application/problem+json", 202),
        ("text/plain", 415),
    ] {
        let reply = send_with(
            app.clone(),
            "POST",
            "/v1/codesign",
            &[("content-type", content_type), ("prefer", "respond-async")],
            serde_json::to_vec(&body).unwrap(),
        )
        .await;
        assert_eq!(reply.status, status, "{content_type}: {}", reply.text);
    }
}

async fn ended_jobs_expire_after_their_ttl(url: String) {
    let settings = Settings {
        job_ttl_s: 1,
        ..Settings::default()
    };
    let app = service(url, settings).await;
    let id = submit(&app, "codesign", &support::worked_instance())
        .await
        .body["id"]
        .as_str()
        .unwrap()
        .to_string();
    finished(&app, &id).await;
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let reply = get(&app, &format!("/v1/jobs/{id}")).await;
        if reply.status == 404 {
            break;
        }
        assert!(Instant::now() < deadline, "the job was kept past its TTL");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

#[tokio::test]
async fn with_the_database_down_the_synchronous_routes_still_answer() {
    // Nothing listens on port 1.
    let state = AppState::new(Settings {
        database_url: Some("postgres://sdmc@127.0.0.1:1/sdmc".into()),
        ..Settings::default()
    });
    start_jobs(&state).unwrap();
    let app = app(state);
    let ready = get(&app, "/readyz").await;
    assert_eq!(ready.status, 200);
    assert_eq!(ready.body["database"], "unavailable");
    let job = submit(&app, "codesign", &support::worked_instance()).await;
    assert_eq!(job.status, 503);
    assert_eq!(job.headers["retry-after"], "2");
    assert_eq!(
        job.body["type"],
        "urn:sdmc-codesign:problem:job-store-unavailable"
    );
    let sync = post_json(app.clone(), "/v1/codesign", &support::worked_instance()).await;
    assert_eq!(sync.status, 200);
    assert_eq!(sync.body["status"], "optimal");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_count_requests_solves_and_jobs() {
    let app = service(sqlite_url(), Settings::default()).await;
    post_json(
        app.clone(),
        "/v1/mati",
        &json!({"L": 17.887, "zeta": 26.5415, "lambda_bar": 0.64}),
    )
    .await;
    let id = submit(&app, "codesign", &support::worked_instance())
        .await
        .body["id"]
        .as_str()
        .unwrap()
        .to_string();
    finished(&app, &id).await;
    let metrics = get(&app, "/metrics").await;
    assert_eq!(metrics.status, 200);
    let text = &metrics.text;
    for line in [
        "sdmc_http_requests_total{method=\"POST\",route=\"/v1/mati\",status=\"200\"} 1",
        "sdmc_http_requests_total{method=\"POST\",route=\"/v1/jobs\",status=\"202\"} 1",
        "sdmc_jobs{state=\"succeeded\"} 1",
        "sdmc_jobs{state=\"queued\"} 0",
        "sdmc_job_tasks_queued 0",
        "sdmc_job_task_attempts 1",
        "sdmc_job_store_up 1",
        "sdmc_computation_slots_in_use 0",
    ] {
        assert!(
            text.lines().any(|l| l == line),
            "{line} missing from\n{text}"
        );
    }
    // The job's solve ran in the jobs' lane and was timed.
    assert!(
        text.contains("sdmc_solve_duration_seconds_count{method=\"exact\",status=\"optimal\"} 1"),
        "{text}"
    );
}

async fn an_unmet_requirement_fails_the_job_and_keeps_the_answer(url: String) {
    let app = service(url, Settings::default()).await;
    let mut body = support::worked_instance();
    body["require"] = json!({"status": ["optimal"], "max_cost": 1.50});
    let sync = post_json(app.clone(), "/v1/codesign", &body).await;
    assert_eq!(sync.status, 422, "{}", sync.text);
    let accepted = submit(&app, "codesign", &body).await;
    assert_eq!(accepted.status, 202, "{}", accepted.text);
    let job = finished(&app, accepted.body["id"].as_str().unwrap()).await;
    assert_eq!(job["state"], "failed", "{job}");
    let problem = &job["problem"];
    assert_eq!(
        problem["type"],
        "urn:sdmc-codesign:problem:requirement-not-met"
    );
    assert_eq!(
        problem["unmet"],
        json!([{"requirement": "max_cost", "wanted": 1.5, "got": sync.body["unmet"][0]["got"]}])
    );
    assert!((problem["unmet"][0]["got"].as_f64().unwrap() - 1.502_328).abs() < 1e-6);
    assert_eq!(untimed(&problem["answer"]), untimed(&sync.body["answer"]));
    assert_eq!(untimed(&job["result"]), untimed(&sync.body["answer"]));
    // Met: the job succeeds as before.
    body["require"] = json!({"status": ["optimal"], "max_cost": 1.51});
    let accepted = submit(&app, "codesign", &body).await;
    let job = finished(&app, accepted.body["id"].as_str().unwrap()).await;
    assert_eq!(job["state"], "succeeded", "{job}");
}

/// A sweep job runs one task per point without the requirement, and holds the joined answer
/// to it: `points: any` is met by one optimal point, the default (all) is not.
async fn a_sweep_job_is_judged_whole_by_its_requirement(url: String) {
    let app = service(url, Settings::default()).await;
    let mut body = golden_request("sweep-require-unmet");
    let accepted = submit(&app, "sweep", &body).await;
    assert_eq!(accepted.body["tasks"]["total"], 2, "{}", accepted.text);
    let job = finished(&app, accepted.body["id"].as_str().unwrap()).await;
    assert_eq!(job["state"], "failed", "{job}");
    assert_eq!(
        job["problem"]["unmet"],
        json!([{"requirement": "points[0].results[0].status", "wanted": ["optimal"], "got": "infeasible"}])
    );
    let sync = post_json(app.clone(), "/v1/sweep", &body).await;
    assert_eq!(
        untimed(&job["problem"]["answer"]["points"]),
        untimed(&sync.body["answer"]["points"])
    );
    body["require"]["points"] = json!("any");
    let accepted = submit(&app, "sweep", &body).await;
    let job = finished(&app, accepted.body["id"].as_str().unwrap()).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["result"]["points"].as_array().unwrap().len(), 2);
}

/// A job is held to the job caps when it is submitted, so that its 202 is a promise: a
/// simulation over the synchronous cap is accepted as a job, one over the job cap is refused
/// at once, naming the cap.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_is_checked_against_the_job_caps_at_submit() {
    let settings = Settings {
        max_sim_steps: 100_000,
        max_job_sim_steps: 10_000_000,
        ..Settings::default()
    };
    let app = service(sqlite_url(), settings).await;
    // 100 runs x 10,000 steps: over the synchronous cap, within the job cap.
    let mut body = support::example("simulate-batch-reactor.json");
    body["runs"] = json!(100);
    body["horizon_s"] = json!(100.0);
    let sync = post_json(app.clone(), "/v1/simulate", &body).await;
    assert_eq!(sync.status, 422, "{}", sync.text);
    assert!(
        sync.body["detail"]
            .as_str()
            .unwrap()
            .contains("(SDMC_MAX_SIM_STEPS)"),
        "{}",
        sync.text
    );
    let accepted = submit(&app, "simulate", &body).await;
    assert_eq!(accepted.status, 202, "{}", accepted.text);
    let id = accepted.body["id"].as_str().unwrap().to_string();
    // 100 runs x 200,000 steps: over the job cap.
    body["horizon_s"] = json!(2000.0);
    let refused = submit(&app, "simulate", &body).await;
    assert_eq!(refused.status, 422, "{}", refused.text);
    assert_eq!(refused.body["field"], "request.interval_s");
    assert_eq!(
        refused.body["detail"],
        "request.interval_s: runs x steps = 100 (counted as 104: runs go 8 at a time) x 200000 \
         exceeds this service's limit of 10000000 simulated transmissions (SDMC_MAX_JOB_SIM_STEPS); lengthen the interval, \
         shorten horizon_s or use fewer runs"
    );
    let job = finished(&app, &id).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["result"]["runs"], 100);
    assert_eq!(job["result"]["diverged_runs"], 0);
}

/// `/readyz` answers from the store's last known state: with PostgreSQL not answering (a proxy
/// in front of it that stops passing bytes), it answers at once, where a ping waits seconds for
/// a connection (3.0 s, past a Kubernetes probe's 2 s), and says `unavailable` once a ping has
/// failed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn readiness_answers_at_once_while_the_store_hangs() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    /// Bytes from `from` to `to` until `hang`: then they are read and dropped.
    async fn pass(
        mut from: tokio::net::tcp::OwnedReadHalf,
        mut to: tokio::net::tcp::OwnedWriteHalf,
        hang: std::sync::Arc<AtomicBool>,
    ) -> std::io::Result<()> {
        let mut buf = vec![0u8; 8192];
        loop {
            let n = from.read(&mut buf).await?;
            if n == 0 {
                return Ok(());
            }
            if !hang.load(Ordering::Relaxed) {
                to.write_all(&buf[..n]).await?;
            }
        }
    }
    let url = postgres_url().await;
    let (server, db) = url.rsplit_once('/').unwrap();
    let upstream = server.rsplit_once('@').unwrap().1.to_string();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let port = listener.local_addr().unwrap().port();
    let hang = std::sync::Arc::new(AtomicBool::new(false));
    let proxy_hang = hang.clone();
    tokio::spawn(async move {
        loop {
            let (client, _) = listener.accept().await.unwrap();
            let hang = proxy_hang.clone();
            let upstream = upstream.clone();
            tokio::spawn(async move {
                let up = tokio::net::TcpStream::connect(upstream).await.unwrap();
                let ((cr, cw), (ur, uw)) = (client.into_split(), up.into_split());
                let _ = tokio::join!(pass(cr, uw, hang.clone()), pass(ur, cw, hang));
            });
        }
    });
    let user = server
        .rsplit_once("//")
        .unwrap()
        .1
        .split('@')
        .next()
        .unwrap();
    let app = service(
        format!("postgres://{user}@127.0.0.1:{port}/{db}"),
        Settings::default(),
    )
    .await;
    assert_eq!(get(&app, "/readyz").await.body["database"], "ok");
    hang.store(true, Ordering::Relaxed);
    let started = Instant::now();
    let mut unavailable = false;
    while started.elapsed() < Duration::from_secs(10) {
        let asked = Instant::now();
        let ready = get(&app, "/readyz").await;
        let took = asked.elapsed();
        assert_eq!(ready.status, 200);
        assert!(took < Duration::from_millis(100), "/readyz took {took:?}");
        if ready.body["database"] == "unavailable" {
            unavailable = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(
        unavailable,
        "the store that hangs was never reported unavailable"
    );
}

/// With tokens, a job belongs to the token that submitted it: another token cannot read, list,
/// stream or cancel it (404, as for a job never submitted), and reusing its Idempotency-Key makes
/// a job of its own instead of learning the other's id.
async fn a_job_belongs_to_the_token_that_submitted_it(url: String) {
    use sdmc_codesign::http::access::Tokens;
    let settings = Settings {
        api_tokens: Tokens::parse("a:token-a\nb:token-b", "test").unwrap(),
        ..Settings::default()
    };
    let app = service(url, settings).await;
    let as_token = |token: &'static str| {
        [
            ("authorization", token),
            ("content-type", "application/json"),
        ]
    };
    let submit_as = |token: &'static str| {
        let app = app.clone();
        async move {
            let body = json!({"kind": "codesign", "request": support::worked_instance()});
            send_with(
                app,
                "POST",
                "/v1/jobs",
                &[
                    ("authorization", token),
                    ("content-type", "application/json"),
                    ("idempotency-key", "nightly"),
                ],
                serde_json::to_vec(&body).unwrap(),
            )
            .await
        }
    };
    let a = submit_as("Bearer token-a").await;
    assert_eq!(a.status, 202, "{}", a.text);
    let id = a.body["id"].as_str().unwrap().to_string();
    let path = format!("/v1/jobs/{id}");
    // b: the same key makes b's own job.
    let b = submit_as("bearer token-b").await;
    assert_eq!(b.status, 202, "{}", b.text);
    assert_ne!(b.body["id"], a.body["id"]);
    // a again: the same job.
    let again = submit_as("Bearer token-a").await;
    assert_eq!(again.status, 200);
    assert_eq!(again.body["id"], a.body["id"]);
    for (method, at) in [
        ("GET", path.clone()),
        ("GET", format!("{path}/events")),
        ("DELETE", path.clone()),
    ] {
        let seen = send_with(
            app.clone(),
            method,
            &at,
            &as_token("Bearer token-b"),
            vec![],
        )
        .await;
        assert_eq!(seen.status, 404, "{method} {at} as b: {}", seen.text);
        assert_eq!(seen.body["type"], "urn:sdmc-codesign:problem:job-not-found");
    }
    let listed = send_with(
        app.clone(),
        "GET",
        "/v1/jobs",
        &as_token("Bearer token-b"),
        vec![],
    )
    .await;
    let ids: Vec<&str> = listed.body["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, [b.body["id"].as_str().unwrap()]);
    let mine = send_with(
        app.clone(),
        "GET",
        &path,
        &as_token("Bearer token-a"),
        vec![],
    )
    .await;
    assert_eq!(mine.status, 200);
    assert_eq!(mine.body["id"], a.body["id"]);
    let listed = send_with(
        app.clone(),
        "GET",
        "/v1/jobs",
        &as_token("Bearer token-a"),
        vec![],
    )
    .await;
    assert_eq!(listed.body["jobs"].as_array().unwrap().len(), 1);
}

/// One answer as a front door gives it: the status the route would send and the JSON body (an
/// answer, or a problem), timings aside.
#[derive(Debug, PartialEq)]
struct FrontDoor {
    status: u16,
    body: Value,
}

/// That `door` answers as the route did: the same status and body, each number at the accuracy
/// it is computed to (an interior point's numbers differ in their last digits from run to run
/// with the BLAS kernel's alignment; `support::golden::tolerance`).
fn assert_alike(route: &FrontDoor, door: &FrontDoor, what: &str) {
    let response = |d: &FrontDoor| support::golden::GoldenResponse {
        status: d.status,
        content_type: "application/json".into(),
        body: d.body.clone(),
    };
    let differences = support::golden::diff(&response(route), &response(door));
    assert!(
        differences.is_empty(),
        "{what} answers otherwise than the route: {differences:#?}"
    );
}

/// The CLI's answer to `body` as a request of the operation `name`: its standard output on
/// success, else the problem on standard error, whose status must match the exit code.
fn through_the_cli(name: &str, body: &[u8]) -> FrontDoor {
    let dir = std::env::temp_dir().join(format!(
        "sdmc-cli-{}-{}",
        std::process::id(),
        sdmc_codesign::jobs::new_id().unwrap()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("request.json");
    std::fs::write(&file, body).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sdmc-codesign"))
        .arg(name)
        .arg(&file)
        .env("OPENBLAS_NUM_THREADS", "1")
        .output()
        .unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    if out.status.success() {
        return FrontDoor {
            status: 200,
            body: untimed(&serde_json::from_slice(&out.stdout).unwrap()),
        };
    }
    let problem: Value = serde_json::from_slice(&out.stderr)
        .unwrap_or_else(|e| panic!("{name}: stderr is a problem ({e}): {:?}", out.stderr));
    let wanted = if problem["type"] == "urn:sdmc-codesign:problem:requirement-not-met" {
        3
    } else {
        2
    };
    assert_eq!(out.status.code(), Some(wanted), "{name}: {problem}");
    FrontDoor {
        status: problem["status"].as_u64().unwrap() as u16,
        body: untimed(&problem),
    }
}

/// The job's answer to `request`: its result when it succeeds, its problem when it fails; a
/// request refused at submission is the refusal, its fields named under `request.`.
async fn through_a_job(app: &Router, kind: &str, request: &Value) -> FrontDoor {
    let accepted = submit(app, kind, request).await;
    if accepted.status != 202 {
        let mut problem = accepted.body.clone();
        if let Some(field) = problem["field"].as_str() {
            let own = field.strip_prefix("request.").unwrap_or("");
            problem["field"] = json!(own);
            let detail = problem["detail"]
                .as_str()
                .unwrap()
                .replacen("request.", "", 1);
            // The caps are the route's (see the test's settings), named as the job's.
            problem["detail"] = json!(detail.replace("SDMC_MAX_JOB_", "SDMC_MAX_"));
        }
        return FrontDoor {
            status: accepted.status.as_u16(),
            body: untimed(&problem),
        };
    }
    let job = finished(app, accepted.body["id"].as_str().unwrap()).await;
    match job["state"].as_str().unwrap() {
        "succeeded" => FrontDoor {
            status: 200,
            body: untimed(&job["result"]),
        },
        _ => FrontDoor {
            status: job["problem"]["status"].as_u64().unwrap() as u16,
            body: untimed(&job["problem"]),
        },
    }
}

/// Every golden request to an operation gets the same answer from its route, from the CLI
/// and (for the operations that run as jobs) from a job: one table behind three front doors.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_golden_request_answers_alike_through_the_route_the_cli_and_a_job() {
    use sdmc_codesign::ops::Operation;
    // Jobs may run longer than requests; here they get the requests' caps, so that a request
    // over them is refused alike.
    let sync = Settings::default();
    let settings = Settings {
        max_job_time_limit_ms: sync.max_time_limit_ms,
        max_job_sim_steps: sync.max_sim_steps,
        ..sync
    };
    let app = service(sqlite_url(), settings).await;
    let mut compared = (0, 0);
    for (path, case) in support::golden::load_cases() {
        let req = &case.request;
        let Some(op) = Operation::from_path(&req.path) else {
            continue;
        };
        if req.method != "POST" || req.content_type().as_deref() != Some("application/json") {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let bytes = req.body_bytes();
        let route = support::send(
            app.clone(),
            "POST",
            &req.path,
            Some("application/json"),
            bytes.clone(),
        )
        .await;
        let route = FrontDoor {
            status: route.status.as_u16(),
            body: untimed(&route.body),
        };
        let cli = through_the_cli(op.name(), &bytes);
        assert_alike(&route, &cli, &format!("{name}: the CLI"));
        compared.0 += 1;
        if let (true, Some(body)) = (op.is_job_kind(), &req.body) {
            let job = through_a_job(&app, op.name(), body).await;
            assert_alike(&route, &job, &format!("{name}: the job"));
            compared.1 += 1;
        }
    }
    assert!(
        compared.0 >= 100 && compared.1 >= 60,
        "compared {compared:?}"
    );
}
