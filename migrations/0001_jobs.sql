-- Jobs and their tasks. The same SQL runs on SQLite and PostgreSQL: times are milliseconds
-- since the Unix epoch, JSON documents are text, flags are integers.
CREATE TABLE jobs (
    id TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    request TEXT NOT NULL,
    state TEXT NOT NULL,
    created_ms BIGINT NOT NULL,
    started_ms BIGINT,
    finished_ms BIGINT,
    tasks_total BIGINT NOT NULL,
    tasks_done BIGINT NOT NULL DEFAULT 0,
    progress TEXT,
    result TEXT,
    problem TEXT,
    cancel_requested BIGINT NOT NULL DEFAULT 0,
    idempotency_key TEXT UNIQUE,
    body_hash TEXT,
    version BIGINT NOT NULL DEFAULT 0
);
CREATE INDEX jobs_by_state ON jobs (state, created_ms, id);
CREATE INDEX jobs_by_creation ON jobs (created_ms, id);

CREATE TABLE tasks (
    job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    idx BIGINT NOT NULL,
    created_ms BIGINT NOT NULL,
    request TEXT NOT NULL,
    state TEXT NOT NULL,
    attempts BIGINT NOT NULL DEFAULT 0,
    lease_owner TEXT,
    lease_until_ms BIGINT,
    progress TEXT,
    result TEXT,
    problem TEXT,
    PRIMARY KEY (job_id, idx)
);
CREATE INDEX tasks_to_claim ON tasks (state, created_ms, job_id, idx);
