-- The open-jobs cap without counting the open jobs: a submission counted every queued and
-- running job (an index range read as long as the queue, dead row versions included), which
-- on PostgreSQL cost more than the job itself. Now two counters: jobs submitted and jobs
-- ended, each bumped in the transaction that stores or ends a job; their difference is the
-- number open. Two rows, so that a submission (which locks 'submitted') and a job's end (which
-- locks 'ended') never wait on each other.
CREATE TABLE job_counts (
    name TEXT PRIMARY KEY,
    n BIGINT NOT NULL
);
INSERT INTO job_counts (name, n)
    SELECT 'submitted', COUNT(*) FROM jobs WHERE state IN ('queued', 'running');
INSERT INTO job_counts (name, n) VALUES ('ended', 0);
