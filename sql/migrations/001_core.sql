-- 001_core: entities, predicates, object features, the append-only evidence
-- log, facts (the belief rule), models, predictions, the affordance view,
-- change notification and the database roles.
--
-- Applied by roar-server in one transaction, recorded in roar.schema_migrations.
-- Everything lives in schema `roar`; functions pin their search_path because
-- the logical-replication apply worker runs with an empty one.

-- Settings of this database: the site name is the one every local
-- observation carries.
CREATE TABLE roar.settings (
  key   text PRIMARY KEY,
  value text NOT NULL
);
INSERT INTO roar.settings (key, value) VALUES ('site', 'local');

CREATE FUNCTION roar.local_site() RETURNS text
LANGUAGE sql STABLE
SET search_path = pg_catalog, pg_temp
AS $$ SELECT value FROM roar.settings WHERE key = 'site' $$;

-- Names of objects, actions, roles, predicates, features and sites: non-empty,
-- no surrounding blanks, no control characters, at most 200 characters.
CREATE DOMAIN roar.name AS text
  CHECK (VALUE <> '' AND length(VALUE) <= 200 AND VALUE = btrim(VALUE)
         AND VALUE !~ '[[:cntrl:]]');

-- Entities. The action's main role is the real role named 'null'.
CREATE TABLE roar.objects (
  name       roar.name PRIMARY KEY,
  created_at timestamptz NOT NULL DEFAULT now()
);
CREATE TABLE roar.actions (
  name       roar.name PRIMARY KEY,
  created_at timestamptz NOT NULL DEFAULT now()
);
CREATE TABLE roar.roles (
  name       roar.name PRIMARY KEY,
  created_at timestamptz NOT NULL DEFAULT now()
);
INSERT INTO roar.roles (name) VALUES ('null'), ('with'), ('from'), ('to'), ('on'), ('in');

-- Planning predicates: (action, role) -> the name planning domains use
-- (paper, Table II: cut/with -> cutWith, cut/null -> cutObj).
CREATE TABLE roar.predicates (
  action     text NOT NULL REFERENCES roar.actions (name),
  role       text NOT NULL REFERENCES roar.roles (name),
  name       roar.name NOT NULL UNIQUE,
  defined_at timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (action, role)
);

-- Named numeric features of objects (e.g. physical properties), used by the
-- learners for objects with few relations.
CREATE TABLE roar.object_features (
  object     text NOT NULL REFERENCES roar.objects (name),
  feature    roar.name NOT NULL,
  value      double precision NOT NULL
             CONSTRAINT object_features_value_finite
             CHECK (value > '-Infinity' AND value < 'Infinity'),
  updated_at timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (object, feature)
);

-- The evidence log. Append-only: a correction is a newer observation. The
-- primary key carries the site, ids are assigned per site by this database's
-- sequence, and entities are referenced by name, which means the same thing on
-- every site, so that sites can share this table by logical replication.
CREATE SEQUENCE roar.observation_id_seq;
CREATE TABLE roar.observations (
  -- Plain text, not roar.name: publication row filters (002_sites) may not
  -- use columns of user-defined types.
  site        text NOT NULL DEFAULT roar.local_site()
              CONSTRAINT observations_site_valid
              CHECK (site <> '' AND length(site) <= 63 AND site = btrim(site)
                     AND site !~ '[[:cntrl:]]'),
  id          bigint NOT NULL DEFAULT nextval('roar.observation_id_seq'),
  object      text NOT NULL REFERENCES roar.objects (name),
  action      text NOT NULL REFERENCES roar.actions (name),
  role        text NOT NULL REFERENCES roar.roles (name),
  -- NaN compares greater than every number in PostgreSQL, so it fails here.
  score       double precision NOT NULL
              CONSTRAINT observations_score_range CHECK (score >= 0 AND score <= 1),
  weight      double precision NOT NULL DEFAULT 1
              CONSTRAINT observations_weight_positive CHECK (weight > 0 AND weight < 'Infinity'),
  source      text NOT NULL
              CONSTRAINT observations_source_known
              CHECK (source IN ('manual', 'domain', 'text', 'execution', 'import')),
  author      text NOT NULL DEFAULT current_user,
  observed_at timestamptz NOT NULL DEFAULT now(),
  request_id  text,
  PRIMARY KEY (site, id)
);
ALTER SEQUENCE roar.observation_id_seq OWNED BY roar.observations.id;
-- Serves the belief rule (newest per cell, site and source) and cell lookups.
CREATE INDEX observations_cell_newest
  ON roar.observations (object, action, role, site, source, observed_at DESC, id DESC);

CREATE FUNCTION roar.observations_append_only() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  RAISE EXCEPTION 'roar.observations is append-only: insert a newer observation instead of updating one'
    USING ERRCODE = 'feature_not_supported';
END
$$;
CREATE TRIGGER observations_append_only BEFORE UPDATE ON roar.observations
  FOR EACH ROW EXECUTE FUNCTION roar.observations_append_only();

-- Client request ids of Observe batches: a retried batch is stored once.
CREATE TABLE roar.requests (
  request_id      text PRIMARY KEY
                  CONSTRAINT requests_id_valid CHECK (request_id <> '' AND length(request_id) <= 200),
  site            text NOT NULL,
  observation_ids bigint[] NOT NULL,
  committed_at    timestamptz NOT NULL DEFAULT now()
);

-- The belief rule. The current observations of a cell are, for each site and
-- source, its newest one (by observed_at, then id). Then
--   score      = sum(w_i * s_i) / sum(w_i)         (weighted mean)
--   confidence = 1 - 2^(-sum(w_i))                  (grows with total weight)
-- The server's read model computes exactly the same (server/src/belief.cc).
CREATE VIEW roar.current_observations AS
SELECT DISTINCT ON (object, action, role, site, source)
       site, id, object, action, role, score, weight, source, author, observed_at
  FROM roar.observations
 ORDER BY object, action, role, site, source, observed_at DESC, id DESC;

CREATE VIEW roar.facts AS
SELECT object, action, role,
       sum(score * weight) / sum(weight)        AS score,
       1 - power(2::double precision, -sum(weight)) AS confidence,
       sum(weight)                              AS total_weight,
       count(*)                                 AS observation_count,
       array_agg(source ORDER BY source)        AS sources,
       max(observed_at)                         AS last_observed
  FROM roar.current_observations
 GROUP BY object, action, role;

-- Trained models. At most one is active: its predictions are served.
CREATE TABLE roar.models (
  version        bigserial PRIMARY KEY,
  learner        roar.name NOT NULL,
  parameters     jsonb NOT NULL DEFAULT '{}',
  training_size  bigint NOT NULL DEFAULT 0 CHECK (training_size >= 0),
  data_snapshot  jsonb NOT NULL DEFAULT '{}',
  metrics        jsonb NOT NULL DEFAULT '{}',
  trained_at     timestamptz NOT NULL DEFAULT now(),
  status         text NOT NULL DEFAULT 'candidate'
                 CONSTRAINT models_status_known
                 CHECK (status IN ('candidate', 'promoted', 'rejected', 'retired')),
  reason         text,
  active         boolean NOT NULL DEFAULT false,
  activated_at   timestamptz
);
CREATE UNIQUE INDEX models_one_active ON roar.models ((true)) WHERE active;

-- Every activation, in order: rollback re-activates the one before.
CREATE TABLE roar.model_activations (
  seq          bigserial PRIMARY KEY,
  version      bigint NOT NULL REFERENCES roar.models (version) ON DELETE CASCADE,
  activated_at timestamptz NOT NULL DEFAULT now()
);

-- Predictions of a model for cells nobody observed.
CREATE TABLE roar.predictions (
  model_version bigint NOT NULL REFERENCES roar.models (version) ON DELETE CASCADE,
  object        text NOT NULL,
  action        text NOT NULL,
  role          text NOT NULL,
  score         double precision NOT NULL
                CONSTRAINT predictions_score_range CHECK (score >= 0 AND score <= 1),
  confidence    double precision NOT NULL
                CONSTRAINT predictions_confidence_range CHECK (confidence >= 0 AND confidence <= 1),
  PRIMARY KEY (model_version, object, action, role)
);

-- Makes `target` the active model (one statement for administrators:
-- SELECT roar.activate_model(3);).
CREATE FUNCTION roar.activate_model(target bigint) RETURNS bigint
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  IF NOT EXISTS (SELECT 1 FROM roar.models WHERE version = target) THEN
    RAISE EXCEPTION 'model % does not exist', target USING ERRCODE = 'no_data_found';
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

-- Retires the active model and re-activates the one active before it
-- (SELECT roar.rollback_model();). Returns the version now active.
CREATE FUNCTION roar.rollback_model() RETURNS bigint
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
     AND m.status <> 'retired'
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

-- The one read surface: known facts first, then the active model's
-- predictions for cells without evidence, each with its provenance.
CREATE VIEW roar.affordances AS
SELECT f.object, f.action, f.role, p.name AS predicate, f.score, f.confidence,
       'known'::text AS provenance, NULL::bigint AS model_version,
       f.observation_count, f.sources, f.last_observed
  FROM roar.facts f
  LEFT JOIN roar.predicates p ON p.action = f.action AND p.role = f.role
UNION ALL
SELECT pr.object, pr.action, pr.role, p.name, pr.score, pr.confidence,
       'inferred'::text, pr.model_version,
       0::bigint, '{}'::text[], NULL::timestamptz
  FROM roar.predictions pr
  JOIN roar.models m ON m.version = pr.model_version AND m.active
  LEFT JOIN roar.predicates p ON p.action = pr.action AND p.role = pr.role
 WHERE NOT EXISTS (SELECT 1 FROM roar.observations o
                    WHERE o.object = pr.object AND o.action = pr.action AND o.role = pr.role);

-- Change notification on channel 'roar_changes'. Payloads:
--   facts:<object>     new evidence for the object
--   object:<object>    a new object
--   features:<object>  the object's feature vector changed
--   predicates         predicate definitions changed
--   models             the active model changed
-- Row triggers, ENABLE ALWAYS, so that rows applied by logical replication
-- notify too. PostgreSQL folds equal notifications within a transaction.
CREATE FUNCTION roar.notify_change() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  IF TG_TABLE_NAME = 'observations' THEN
    PERFORM pg_notify('roar_changes', 'facts:' || NEW.object);
  ELSIF TG_TABLE_NAME = 'objects' THEN
    PERFORM pg_notify('roar_changes', 'object:' || NEW.name);
  ELSIF TG_TABLE_NAME = 'object_features' THEN
    IF TG_OP = 'DELETE' THEN
      PERFORM pg_notify('roar_changes', 'features:' || OLD.object);
    ELSE
      PERFORM pg_notify('roar_changes', 'features:' || NEW.object);
    END IF;
  ELSIF TG_TABLE_NAME = 'predicates' THEN
    PERFORM pg_notify('roar_changes', 'predicates');
  ELSIF TG_TABLE_NAME = 'models' THEN
    PERFORM pg_notify('roar_changes', 'models');
  END IF;
  RETURN NULL;
END
$$;

CREATE TRIGGER observations_notify AFTER INSERT ON roar.observations
  FOR EACH ROW EXECUTE FUNCTION roar.notify_change();
ALTER TABLE roar.observations ENABLE ALWAYS TRIGGER observations_notify;
CREATE TRIGGER objects_notify AFTER INSERT ON roar.objects
  FOR EACH ROW EXECUTE FUNCTION roar.notify_change();
ALTER TABLE roar.objects ENABLE ALWAYS TRIGGER objects_notify;
CREATE TRIGGER object_features_notify AFTER INSERT OR UPDATE OR DELETE ON roar.object_features
  FOR EACH ROW EXECUTE FUNCTION roar.notify_change();
ALTER TABLE roar.object_features ENABLE ALWAYS TRIGGER object_features_notify;
CREATE TRIGGER predicates_notify AFTER INSERT OR UPDATE OR DELETE ON roar.predicates
  FOR EACH ROW EXECUTE FUNCTION roar.notify_change();
ALTER TABLE roar.predicates ENABLE ALWAYS TRIGGER predicates_notify;
CREATE TRIGGER models_notify AFTER UPDATE OF active OR DELETE ON roar.models
  FOR EACH ROW EXECUTE FUNCTION roar.notify_change();
ALTER TABLE roar.models ENABLE ALWAYS TRIGGER models_notify;

-- Database roles with least privilege (cluster-wide; created when the
-- migrating user may create roles, otherwise left to the administrator):
--   roar_reader  reads everything in schema roar
--   roar_writer  + appends evidence, creates entities, sets features
--   roar_admin   + predicates, models, predictions, settings
DO $roles$
DECLARE
  may_create boolean;
BEGIN
  SELECT rolsuper OR rolcreaterole INTO may_create FROM pg_roles WHERE rolname = current_user;
  IF may_create THEN
    IF NOT EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_reader') THEN
      CREATE ROLE roar_reader NOLOGIN;
    END IF;
    IF NOT EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_writer') THEN
      CREATE ROLE roar_writer NOLOGIN;
    END IF;
    IF NOT EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_admin') THEN
      CREATE ROLE roar_admin NOLOGIN;
    END IF;
  END IF;
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_reader') THEN
    GRANT USAGE ON SCHEMA roar TO roar_reader;
    GRANT SELECT ON ALL TABLES IN SCHEMA roar TO roar_reader;
    GRANT EXECUTE ON FUNCTION roar.local_site() TO roar_reader;
  END IF;
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_writer') THEN
    GRANT roar_reader TO roar_writer;
    GRANT INSERT ON roar.observations, roar.requests, roar.objects, roar.actions, roar.roles
      TO roar_writer;
    GRANT INSERT, UPDATE, DELETE ON roar.object_features TO roar_writer;
    GRANT INSERT ON roar.predicates TO roar_writer;
    GRANT USAGE ON SEQUENCE roar.observation_id_seq TO roar_writer;
  END IF;
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_admin') THEN
    GRANT roar_writer TO roar_admin;
    GRANT INSERT, UPDATE, DELETE ON roar.predicates, roar.models, roar.model_activations,
      roar.predictions, roar.settings TO roar_admin;
    GRANT DELETE ON roar.observations, roar.requests TO roar_admin;
    GRANT USAGE ON ALL SEQUENCES IN SCHEMA roar TO roar_admin;
    GRANT EXECUTE ON FUNCTION roar.activate_model(bigint), roar.rollback_model() TO roar_admin;
  END IF;
END
$roles$;
