-- 005_prediction_writes: a model's predictions are checked against roar.models
-- once per statement instead of once per row.
--
-- A training job writes tens of thousands of predictions with one COPY. The
-- foreign key of 001 ran its check (a query and a row lock on the model) for
-- every row: two thirds of the COPY's time. The same guarantees, per
-- statement, checked with the owner's rights as the key's were:
--   * a prediction names an existing model (SQLSTATE 23503 otherwise, as the
--     key gave), and the models it names are locked FOR KEY SHARE until the
--     writing transaction ends, so that a concurrent DELETE waits for it;
--   * deleting a model deletes its predictions (ON DELETE CASCADE before),
--     and so does TRUNCATE roar.models CASCADE;
--   * a model's version cannot change while it has predictions.
-- Deleting or renumbering models is done at READ COMMITTED (psql's default):
-- under REPEATABLE READ or SERIALIZABLE the statement's snapshot could miss
-- predictions a training job committed meanwhile, so it is refused (0A000).

ALTER TABLE roar.predictions DROP CONSTRAINT predictions_model_version_fkey;

CREATE FUNCTION roar.predictions_check_models() RETURNS trigger
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog, pg_temp AS $$
DECLARE
  wanted bigint;
  locked bigint;
  missing bigint;
BEGIN
  SELECT count(DISTINCT model_version) INTO wanted FROM written;
  -- Locks and counts in one statement: a model is either locked or missing.
  SELECT count(*) INTO locked
    FROM (SELECT 1 FROM roar.models m
           WHERE m.version IN (SELECT model_version FROM written)
             FOR KEY SHARE OF m) l;
  IF locked < wanted THEN
    SELECT w.model_version INTO missing
      FROM (SELECT DISTINCT model_version FROM written) w
     WHERE NOT EXISTS (SELECT 1 FROM roar.models m WHERE m.version = w.model_version)
     ORDER BY 1 LIMIT 1;
    RAISE EXCEPTION 'insert or update on table "predictions" names model %, which does not exist',
      missing
      USING ERRCODE = 'foreign_key_violation', TABLE = 'predictions';
  END IF;
  RETURN NULL;
END $$;

CREATE TRIGGER predictions_model_exists_insert
  AFTER INSERT ON roar.predictions REFERENCING NEW TABLE AS written
  FOR EACH STATEMENT EXECUTE FUNCTION roar.predictions_check_models();
CREATE TRIGGER predictions_model_exists_update
  AFTER UPDATE ON roar.predictions REFERENCING NEW TABLE AS written
  FOR EACH STATEMENT EXECUTE FUNCTION roar.predictions_check_models();

-- Refuses a change of models outside READ COMMITTED (see above).
CREATE FUNCTION roar.models_require_read_committed(what text) RETURNS void
LANGUAGE plpgsql SET search_path = pg_catalog, pg_temp AS $$
BEGIN
  IF current_setting('transaction_isolation') <> 'read committed' THEN
    RAISE EXCEPTION '% of roar.models needs READ COMMITTED isolation, not %', what,
      upper(current_setting('transaction_isolation'))
      USING ERRCODE = 'feature_not_supported',
            HINT = 'a training job may be writing predictions of the model: run it in a READ COMMITTED transaction';
  END IF;
END $$;

CREATE FUNCTION roar.models_delete_predictions() RETURNS trigger
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog, pg_temp AS $$
BEGIN
  IF EXISTS (SELECT 1 FROM deleted) THEN
    PERFORM roar.models_require_read_committed('DELETE');
    DELETE FROM roar.predictions p USING deleted d WHERE p.model_version = d.version;
  END IF;
  RETURN NULL;
END $$;

CREATE TRIGGER models_delete_predictions
  AFTER DELETE ON roar.models REFERENCING OLD TABLE AS deleted
  FOR EACH STATEMENT EXECUTE FUNCTION roar.models_delete_predictions();

CREATE FUNCTION roar.models_truncate_predictions() RETURNS trigger
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog, pg_temp AS $$
BEGIN
  TRUNCATE roar.predictions;
  RETURN NULL;
END $$;

CREATE TRIGGER models_truncate_predictions
  AFTER TRUNCATE ON roar.models
  FOR EACH STATEMENT EXECUTE FUNCTION roar.models_truncate_predictions();

CREATE FUNCTION roar.models_keep_version() RETURNS trigger
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog, pg_temp AS $$
BEGIN
  PERFORM roar.models_require_read_committed('a version change');
  IF EXISTS (SELECT 1 FROM roar.predictions WHERE model_version = OLD.version) THEN
    RAISE EXCEPTION 'model % has predictions: its version cannot change', OLD.version
      USING ERRCODE = 'foreign_key_violation', TABLE = 'models';
  END IF;
  RETURN NEW;
END $$;

CREATE TRIGGER models_keep_version
  BEFORE UPDATE OF version ON roar.models
  FOR EACH ROW WHEN (OLD.version IS DISTINCT FROM NEW.version)
  EXECUTE FUNCTION roar.models_keep_version();
