-- Jobs belong to the token that submitted them ('' when the service has no tokens): only that
-- token sees, lists or cancels them. An Idempotency-Key is kept as 'owner:key' for a token's
-- job, so keys are per token.
ALTER TABLE jobs ADD COLUMN owner TEXT NOT NULL DEFAULT '';
CREATE INDEX jobs_by_owner ON jobs (owner, created_ms, id);
