-- A task may carry many of its job's points (a sweep's points go in chunks, so that a task is
-- worth claiming): each task says how many, and the job counts its points as it counts its tasks.
-- Jobs stored before carried one point per task.
ALTER TABLE tasks ADD COLUMN points BIGINT NOT NULL DEFAULT 1;
ALTER TABLE jobs ADD COLUMN points_total BIGINT NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN points_done BIGINT NOT NULL DEFAULT 0;
UPDATE jobs SET points_total = tasks_total, points_done = tasks_done;
