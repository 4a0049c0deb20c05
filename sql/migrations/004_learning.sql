-- 004_learning: background learning — training jobs, what a model stores
-- about its predictions, and activation that refuses models whose
-- predictions were pruned.
--
-- Models, jobs and predictions stay local to a site (every site trains on
-- all the evidence it holds); nothing here is published.

-- Training jobs, one row each, readable with psql. A job is queued, runs on
-- one server's training thread and ends succeeded (a model was stored,
-- promoted or not), failed or cancelled; a job left queued or running by a
-- server that stopped is marked failed ('interrupted') when a server starts
-- and finds no live connection of that server.
CREATE TABLE roar.training_jobs (
  id              bigserial PRIMARY KEY,
  learner         roar.name NOT NULL,
  parameters      jsonb NOT NULL DEFAULT '{}',
  -- Why it ran: 'request' (StartTraining), 'evidence' (enough new evidence)
  -- or 'schedule' (time since the last training, with new evidence).
  trigger         text NOT NULL DEFAULT 'request'
                  CONSTRAINT training_jobs_trigger_known
                  CHECK (trigger IN ('request', 'evidence', 'schedule')),
  state           text NOT NULL DEFAULT 'queued'
                  CONSTRAINT training_jobs_state_known
                  CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  progress        double precision NOT NULL DEFAULT 0
                  CONSTRAINT training_jobs_progress_range CHECK (progress >= 0 AND progress <= 1),
  log             text[] NOT NULL DEFAULT '{}',
  error           text,
  model_version   bigint REFERENCES roar.models (version) ON DELETE SET NULL,
  -- The server that accepted it (its instance id) and the client's request id
  -- (a retried StartTraining returns the first job).
  server_instance text NOT NULL,
  request_id      text UNIQUE
                  CONSTRAINT training_jobs_request_id_valid
                  CHECK (request_id <> '' AND length(request_id) <= 200),
  created_at      timestamptz NOT NULL DEFAULT now(),
  started_at      timestamptz,
  finished_at     timestamptz
);
CREATE INDEX training_jobs_unfinished ON roar.training_jobs (state)
  WHERE state IN ('queued', 'running');

-- How many predictions a model stored, and when they were deleted by the
-- retention setting (the row itself is kept: the history of models).
ALTER TABLE roar.models
  ADD COLUMN prediction_count bigint NOT NULL DEFAULT 0 CHECK (prediction_count >= 0),
  ADD COLUMN predictions_pruned_at timestamptz;

-- Makes `target` the active model (SELECT roar.activate_model(3);). A model
-- whose predictions were pruned cannot be activated: it would serve nothing.
CREATE OR REPLACE FUNCTION roar.activate_model(target bigint) RETURNS bigint
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
DECLARE
  pruned timestamptz;
BEGIN
  SELECT predictions_pruned_at INTO pruned FROM roar.models WHERE version = target;
  IF NOT FOUND THEN
    RAISE EXCEPTION 'model % does not exist', target USING ERRCODE = 'no_data_found';
  END IF;
  IF pruned IS NOT NULL THEN
    RAISE EXCEPTION 'the predictions of model % were pruned at % (retention); train a new model',
      target, pruned USING ERRCODE = 'object_not_in_prerequisite_state';
  END IF;
  UPDATE roar.models SET active = false WHERE active AND version <> target;
  UPDATE roar.models
     SET active = true, activated_at = now(),
         status = CASE WHEN status IN ('candidate', 'rejected', 'retired') THEN 'promoted' ELSE status END,
         reason = CASE WHEN status = 'promoted' THEN reason ELSE 'activated by hand' END
   WHERE version = target AND NOT active;
  INSERT INTO roar.model_activations (version) VALUES (target);
  RETURN target;
END
$$;

-- Retires the active model and re-activates the one active before it whose
-- predictions are still stored (SELECT roar.rollback_model();).
CREATE OR REPLACE FUNCTION roar.rollback_model() RETURNS bigint
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
DECLARE
  current_version bigint;
  current_seq bigint;
  previous_version bigint;
BEGIN
  SELECT version INTO current_version FROM roar.models WHERE active;
  IF current_version IS NULL THEN
    RAISE EXCEPTION 'no model is active' USING ERRCODE = 'no_data_found';
  END IF;
  SELECT max(seq) INTO current_seq FROM roar.model_activations WHERE version = current_version;
  SELECT a.version INTO previous_version
    FROM roar.model_activations a JOIN roar.models m ON m.version = a.version
   WHERE a.seq < coalesce(current_seq, 0) AND a.version <> current_version
     AND m.status <> 'retired' AND m.predictions_pruned_at IS NULL
   ORDER BY a.seq DESC LIMIT 1;
  IF previous_version IS NULL THEN
    RAISE EXCEPTION 'no earlier model to roll back to (active: %)', current_version
      USING ERRCODE = 'no_data_found';
  END IF;
  UPDATE roar.models SET active = false, status = 'retired', reason = 'rolled back'
   WHERE version = current_version;
  UPDATE roar.models SET active = true, activated_at = now() WHERE version = previous_version;
  INSERT INTO roar.model_activations (version) VALUES (previous_version);
  RETURN previous_version;
END
$$;

DO $roles$
BEGIN
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_reader') THEN
    GRANT SELECT ON roar.training_jobs TO roar_reader;
  END IF;
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_admin') THEN
    GRANT INSERT, UPDATE, DELETE ON roar.training_jobs TO roar_admin;
    GRANT USAGE ON SEQUENCE roar.training_jobs_id_seq TO roar_admin;
  END IF;
END
$roles$;
