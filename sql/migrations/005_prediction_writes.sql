-- 005_prediction_writes: a model's predictions are checked against roar.models
-- once per statement instead of once per row.
--
-- A training job writes tens of thousands of predictions with one COPY. The
-- foreign key of 001 ran its check (a query and a row lock on the model) for
-- every row: two thirds of the COPY's time. The same guarantees, per
-- statement:
--   * a prediction names an existing model (SQLSTATE 23503 otherwise, as the
--     key gave), and the models it names are locked FOR KEY SHARE until the
--     writing transaction ends, so that a concurrent DELETE waits for it;
--   * deleting a model deletes its predictions (ON DELETE CASCADE before);
--   * a model's version cannot change while it has predictions.

ALTER TABLE roar.predictions DROP CONSTRAINT predictions_model_version_fkey;

CREATE FUNCTION roar.predictions_check_models() RETURNS trigger
LANGUAGE plpgsql AS $$
DECLARE
  missing bigint;
BEGIN
  PERFORM 1 FROM roar.models m
   WHERE m.version IN (SELECT DISTINCT model_version FROM written)
     FOR KEY SHARE OF m;
  SELECT w.model_version INTO missing
    FROM (SELECT DISTINCT model_version FROM written) w
   WHERE NOT EXISTS (SELECT 1 FROM roar.models m WHERE m.version = w.model_version)
   LIMIT 1;
  IF FOUND THEN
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

CREATE FUNCTION roar.models_delete_predictions() RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
  DELETE FROM roar.predictions p USING deleted d WHERE p.model_version = d.version;
  RETURN NULL;
END $$;

CREATE TRIGGER models_delete_predictions
  AFTER DELETE ON roar.models REFERENCING OLD TABLE AS deleted
  FOR EACH STATEMENT EXECUTE FUNCTION roar.models_delete_predictions();

CREATE FUNCTION roar.models_keep_version() RETURNS trigger
LANGUAGE plpgsql AS $$
BEGIN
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
