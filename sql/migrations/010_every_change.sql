-- 010_every_change: every change of what the read model serves raises a
-- notification: INSERT, UPDATE, DELETE and TRUNCATE of observations, objects,
-- predicates, object features, models and predictions (001 notified on
-- inserts of evidence and objects only, so a DELETE in psql was never seen).
--
-- Payloads on channel 'roar_changes' (001's, and new ones):
--   facts:<object>        the object's evidence changed (insert, update, delete)
--   object:<object>       the object was created, renamed or deleted
--   features:<object>     the object's feature vector changed
--   predictions:<object>  the active model's predictions of the object changed
--   predicates            predicate definitions changed
--   models                the active model changed (or its row was touched)
--   reload                a TRUNCATE: the server reloads everything
--   reload:<kind>:<n>     one statement changed more than 10,000 (n) objects'
--                         <kind> (facts, object, ...): the server reloads everything
--   mark:<instance>:<n>   sent by roar-server itself inside its own write
--                         transactions (read-your-writes, server/src/write_fence.h)
--
-- Local statements notify once per statement and object, from statement
-- triggers over transition tables: a COPY of a million rows costs one trigger
-- call, not a million. The logical-replication apply worker fires row triggers
-- only (and runs with session_replication_role = replica), so the row
-- triggers of 001 stay for it as ENABLE REPLICA triggers; the statement
-- triggers are ENABLE ORIGIN (the default), so no change notifies twice.
-- TRUNCATE triggers are ENABLE ALWAYS.

-- One notification per object named in `objects`; over 10,000, one reload.
CREATE FUNCTION roar.notify_objects(kind text, objects text[]) RETURNS void
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  IF objects IS NULL OR cardinality(objects) = 0 THEN
    RETURN;
  END IF;
  IF cardinality(objects) > 10000 THEN
    PERFORM pg_notify('roar_changes', 'reload:' || kind || ':' || cardinality(objects));
    RETURN;
  END IF;
  PERFORM pg_notify('roar_changes', kind || ':' || o) FROM unnest(objects) AS o;
END
$$;

-- Statement triggers of tables whose rows name an object in column `object`
-- (observations, object_features): TG_ARGV[0] is the payload kind.
CREATE FUNCTION roar.notify_inserted_objects() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM roar.notify_objects(TG_ARGV[0], (SELECT array_agg(DISTINCT object::text) FROM new_rows));
  RETURN NULL;
END
$$;
CREATE FUNCTION roar.notify_deleted_objects() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM roar.notify_objects(TG_ARGV[0], (SELECT array_agg(DISTINCT object::text) FROM old_rows));
  RETURN NULL;
END
$$;
CREATE FUNCTION roar.notify_updated_objects() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM roar.notify_objects(TG_ARGV[0], (SELECT array_agg(DISTINCT o) FROM (
    SELECT object::text AS o FROM old_rows UNION SELECT object::text FROM new_rows) u));
  RETURN NULL;
END
$$;

-- roar.objects names its object in column `name`.
CREATE FUNCTION roar.notify_inserted_entities() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM roar.notify_objects('object', (SELECT array_agg(DISTINCT name::text) FROM new_rows));
  RETURN NULL;
END
$$;
CREATE FUNCTION roar.notify_deleted_entities() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM roar.notify_objects('object', (SELECT array_agg(DISTINCT name::text) FROM old_rows));
  RETURN NULL;
END
$$;
CREATE FUNCTION roar.notify_updated_entities() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM roar.notify_objects('object', (SELECT array_agg(DISTINCT o) FROM (
    SELECT name::text AS o FROM old_rows UNION SELECT name::text FROM new_rows) u));
  RETURN NULL;
END
$$;

-- Predictions matter only for the active model: a training job's COPY of a
-- candidate's predictions notifies nothing (its activation does: 'models').
CREATE FUNCTION roar.notify_inserted_predictions() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM roar.notify_objects('predictions', (
    SELECT array_agg(DISTINCT r.object) FROM new_rows r
      JOIN roar.models m ON m.version = r.model_version AND m.active));
  RETURN NULL;
END
$$;
CREATE FUNCTION roar.notify_deleted_predictions() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM roar.notify_objects('predictions', (
    SELECT array_agg(DISTINCT r.object) FROM old_rows r
      JOIN roar.models m ON m.version = r.model_version AND m.active));
  RETURN NULL;
END
$$;
CREATE FUNCTION roar.notify_updated_predictions() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM roar.notify_objects('predictions', (
    SELECT array_agg(DISTINCT u.object) FROM (
      SELECT object, model_version FROM old_rows
      UNION SELECT object, model_version FROM new_rows) u
      JOIN roar.models m ON m.version = u.model_version AND m.active));
  RETURN NULL;
END
$$;

CREATE FUNCTION roar.notify_reload() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM pg_notify('roar_changes', 'reload');
  RETURN NULL;
END
$$;

-- observations: the row trigger of 001 for replicated rows only.
ALTER TABLE roar.observations ENABLE REPLICA TRIGGER observations_notify;
CREATE TRIGGER observations_notify_insert AFTER INSERT ON roar.observations
  REFERENCING NEW TABLE AS new_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_inserted_objects('facts');
CREATE TRIGGER observations_notify_update AFTER UPDATE ON roar.observations
  REFERENCING OLD TABLE AS old_rows NEW TABLE AS new_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_updated_objects('facts');
CREATE TRIGGER observations_notify_delete AFTER DELETE ON roar.observations
  REFERENCING OLD TABLE AS old_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_deleted_objects('facts');
CREATE TRIGGER observations_notify_truncate AFTER TRUNCATE ON roar.observations
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_reload();
ALTER TABLE roar.observations ENABLE ALWAYS TRIGGER observations_notify_truncate;

-- objects: the row trigger of 001 (inserts) for the objects a replicated
-- observation creates; statements notify inserts, renames and deletes.
ALTER TABLE roar.objects ENABLE REPLICA TRIGGER objects_notify;
CREATE TRIGGER objects_notify_insert AFTER INSERT ON roar.objects
  REFERENCING NEW TABLE AS new_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_inserted_entities();
CREATE TRIGGER objects_notify_update AFTER UPDATE ON roar.objects
  REFERENCING OLD TABLE AS old_rows NEW TABLE AS new_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_updated_entities();
CREATE TRIGGER objects_notify_delete AFTER DELETE ON roar.objects
  REFERENCING OLD TABLE AS old_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_deleted_entities();
CREATE TRIGGER objects_notify_truncate AFTER TRUNCATE ON roar.objects
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_reload();
ALTER TABLE roar.objects ENABLE ALWAYS TRIGGER objects_notify_truncate;

-- object_features and predicates keep their row triggers of 001 (INSERT,
-- UPDATE, DELETE); TRUNCATE is new.
CREATE TRIGGER object_features_notify_truncate AFTER TRUNCATE ON roar.object_features
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_reload();
ALTER TABLE roar.object_features ENABLE ALWAYS TRIGGER object_features_notify_truncate;
CREATE TRIGGER predicates_notify_truncate AFTER TRUNCATE ON roar.predicates
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_reload();
ALTER TABLE roar.predicates ENABLE ALWAYS TRIGGER predicates_notify_truncate;

-- models: 001 notified UPDATE OF active and DELETE; a model inserted active
-- and TRUNCATE are new.
CREATE TRIGGER models_notify_insert AFTER INSERT ON roar.models
  FOR EACH ROW WHEN (NEW.active) EXECUTE FUNCTION roar.notify_change();
ALTER TABLE roar.models ENABLE ALWAYS TRIGGER models_notify_insert;
CREATE TRIGGER models_notify_truncate AFTER TRUNCATE ON roar.models
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_reload();
ALTER TABLE roar.models ENABLE ALWAYS TRIGGER models_notify_truncate;

-- predictions: nothing notified before.
CREATE TRIGGER predictions_notify_insert AFTER INSERT ON roar.predictions
  REFERENCING NEW TABLE AS new_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_inserted_predictions();
CREATE TRIGGER predictions_notify_update AFTER UPDATE ON roar.predictions
  REFERENCING OLD TABLE AS old_rows NEW TABLE AS new_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_updated_predictions();
CREATE TRIGGER predictions_notify_delete AFTER DELETE ON roar.predictions
  REFERENCING OLD TABLE AS old_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_deleted_predictions();
CREATE TRIGGER predictions_notify_truncate AFTER TRUNCATE ON roar.predictions
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_reload();
ALTER TABLE roar.predictions ENABLE ALWAYS TRIGGER predictions_notify_truncate;
