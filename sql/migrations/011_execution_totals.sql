-- 011_execution_totals: the per-cell sums of execution outcomes kept in a
-- table, so that reading a cell's evidence costs the same however often the
-- cell was executed.
--
-- 008's roar.current_evidence folded every execution of a cell into one row
-- at query time (a GROUP BY over roar.observations), so each change of the
-- read model, and every training job, read every execution ever made of the
-- cells it touched: a robot that kept executing the same cells wrote slower
-- and slower (the soak of issue 19 fell from 1,950 to 825 observations/s in
-- ten minutes). roar.execution_totals holds, per (object, action, role), the
-- figures the belief rule needs of its executions: Σ w, Σ w s, Σ w s², their
-- number and the newest time. The statements (one current row per site and
-- source) get a partial index of their own, for the same reason.
--
-- Kept by triggers on roar.observations, like 010's notifications:
--   INSERT    local statements add their executions in one upsert per
--             statement (a transition table, cells in key order so that two
--             writers never deadlock on each other); replicated rows (the
--             apply worker fires row triggers only, as session_replication_role
--             = replica) add themselves one by one (ENABLE REPLICA);
--   DELETE    the cells touched are recomputed from the rows left (a cell
--             with none left loses its row); so are those of an UPDATE, which
--             only a session with session_replication_role = replica can make
--             (001's append-only trigger refuses it elsewhere);
--   TRUNCATE  empties the totals too (ENABLE ALWAYS).
-- The functions are SECURITY DEFINER: the totals are the schema's own
-- bookkeeping, not a table any role writes to. Each also checks
-- session_replication_role itself, so that a trigger whose mode an
-- administrator reset (ALTER TABLE ... ENABLE TRIGGER makes it ORIGIN) still
-- counts every row once.
CREATE TABLE roar.execution_totals (
  object          text NOT NULL,
  action          text NOT NULL,
  role            text NOT NULL,
  weight          double precision NOT NULL,  -- Σ w
  weighted_score  double precision NOT NULL,  -- Σ w s
  weighted_square double precision NOT NULL,  -- Σ w s²
  observations    bigint NOT NULL,
  newest          timestamptz NOT NULL,
  PRIMARY KEY (object, action, role)
);

-- Computes every cell's totals again from roar.observations, for an
-- administrator who changed observations with the triggers off
-- (pg_restore --disable-triggers, ALTER TABLE ... DISABLE TRIGGER): SELECT
-- roar.rebuild_execution_totals(); returns the number of executed cells and
-- makes every server reload. Writes of observations wait meanwhile.
CREATE FUNCTION roar.rebuild_execution_totals() RETURNS bigint
LANGUAGE plpgsql
SECURITY DEFINER
SET search_path = pg_catalog, pg_temp
AS $$
DECLARE
  cells bigint;
BEGIN
  LOCK TABLE roar.observations IN SHARE MODE;
  LOCK TABLE roar.execution_totals IN EXCLUSIVE MODE;
  DELETE FROM roar.execution_totals;
  INSERT INTO roar.execution_totals
  SELECT object, action, role, sum(weight), sum(weight * score), sum(weight * score * score),
         count(*), max(observed_at)
    FROM roar.observations
   WHERE source = 'execution'
   GROUP BY object, action, role;
  GET DIAGNOSTICS cells = ROW_COUNT;
  PERFORM pg_notify('roar_changes', 'reload');
  RETURN cells;
END
$$;
SELECT roar.rebuild_execution_totals();

-- The trigger functions below run as the schema's owner: they refuse to run
-- for any table but roar.observations (and nobody but the owner may call
-- them: EXECUTE is revoked from PUBLIC at the end), and each counts only the
-- changes of its kind of session.
CREATE FUNCTION roar.execution_totals_fire(relid oid, replica boolean) RETURNS boolean
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  IF relid <> 'roar.observations'::regclass THEN
    RAISE EXCEPTION 'execution totals are kept for roar.observations only'
      USING ERRCODE = 'insufficient_privilege';
  END IF;
  -- Whether this trigger's kind (row triggers for replica sessions,
  -- statement triggers for the others) counts the change: also when a
  -- trigger's mode was reset (ENABLE TRIGGER makes a REPLICA one ORIGIN),
  -- every row is counted once.
  RETURN (current_setting('session_replication_role') = 'replica') = replica;
END
$$;

-- Local INSERT statements: one upsert of the statement's executions.
CREATE FUNCTION roar.execution_totals_add_rows() RETURNS trigger
LANGUAGE plpgsql
SECURITY DEFINER
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  IF NOT roar.execution_totals_fire(TG_RELID, false) THEN
    RETURN NULL;
  END IF;
  INSERT INTO roar.execution_totals AS t
  SELECT object, action, role, sum(weight), sum(weight * score), sum(weight * score * score),
         count(*), max(observed_at)
    FROM new_rows
   WHERE source = 'execution'
   GROUP BY object, action, role
   ORDER BY object, action, role
  ON CONFLICT (object, action, role) DO UPDATE
     SET weight = t.weight + EXCLUDED.weight,
         weighted_score = t.weighted_score + EXCLUDED.weighted_score,
         weighted_square = t.weighted_square + EXCLUDED.weighted_square,
         observations = t.observations + EXCLUDED.observations,
         newest = greatest(t.newest, EXCLUDED.newest);
  RETURN NULL;
END
$$;

-- Replicated rows: each adds itself.
CREATE FUNCTION roar.execution_totals_add_row() RETURNS trigger
LANGUAGE plpgsql
SECURITY DEFINER
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  IF NOT roar.execution_totals_fire(TG_RELID, true) THEN
    RETURN NULL;
  END IF;
  INSERT INTO roar.execution_totals AS t
  VALUES (NEW.object, NEW.action, NEW.role, NEW.weight, NEW.weight * NEW.score,
          NEW.weight * NEW.score * NEW.score, 1, NEW.observed_at)
  ON CONFLICT (object, action, role) DO UPDATE
     SET weight = t.weight + EXCLUDED.weight,
         weighted_score = t.weighted_score + EXCLUDED.weighted_score,
         weighted_square = t.weighted_square + EXCLUDED.weighted_square,
         observations = t.observations + 1,
         newest = greatest(t.newest, EXCLUDED.newest);
  RETURN NULL;
END
$$;

-- The totals of `cells` (object, action, role) computed again from the rows
-- of roar.observations.
CREATE FUNCTION roar.execution_totals_recompute(objects text[], actions text[], roles text[])
RETURNS void
LANGUAGE plpgsql
SECURITY DEFINER
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  DELETE FROM roar.execution_totals t
   USING unnest(objects, actions, roles) AS c(object, action, role)
   WHERE t.object = c.object AND t.action = c.action AND t.role = c.role;
  INSERT INTO roar.execution_totals
  SELECT o.object, o.action, o.role, sum(o.weight), sum(o.weight * o.score),
         sum(o.weight * o.score * o.score), count(*), max(o.observed_at)
    FROM roar.observations o
    JOIN (SELECT DISTINCT * FROM unnest(objects, actions, roles)) AS c(object, action, role)
      ON o.object = c.object AND o.action = c.action AND o.role = c.role
   WHERE o.source = 'execution'
   GROUP BY o.object, o.action, o.role
   ORDER BY o.object, o.action, o.role
  -- Two recomputes of one cell at once: the later one's sums win, both
  -- computed from committed rows.
  ON CONFLICT (object, action, role) DO UPDATE
     SET weight = EXCLUDED.weight, weighted_score = EXCLUDED.weighted_score,
         weighted_square = EXCLUDED.weighted_square, observations = EXCLUDED.observations,
         newest = EXCLUDED.newest;
END
$$;

-- Local DELETE statements: the cells of the executions they touched. (A local
-- UPDATE is refused by 001's append-only trigger.)
CREATE FUNCTION roar.execution_totals_recompute_deleted() RETURNS trigger
LANGUAGE plpgsql
SECURITY DEFINER
SET search_path = pg_catalog, pg_temp
AS $$
DECLARE
  objects text[];
  actions text[];
  roles text[];
BEGIN
  IF NOT roar.execution_totals_fire(TG_RELID, false) THEN
    RETURN NULL;
  END IF;
  SELECT array_agg(object ORDER BY object, action, role), array_agg(action ORDER BY object, action, role),
         array_agg(role ORDER BY object, action, role)
    INTO objects, actions, roles
    FROM (SELECT DISTINCT object, action, role FROM old_rows WHERE source = 'execution') c;
  IF objects IS NOT NULL THEN
    PERFORM roar.execution_totals_recompute(objects, actions, roles);
  END IF;
  RETURN NULL;
END
$$;
-- The same for one row changed with session_replication_role = replica.
CREATE FUNCTION roar.execution_totals_recompute_row() RETURNS trigger
LANGUAGE plpgsql
SECURITY DEFINER
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  IF NOT roar.execution_totals_fire(TG_RELID, true) THEN
    RETURN NULL;
  END IF;
  IF OLD.source = 'execution' THEN
    PERFORM roar.execution_totals_recompute(ARRAY[OLD.object], ARRAY[OLD.action], ARRAY[OLD.role]);
  END IF;
  IF TG_OP = 'UPDATE' AND NEW.source = 'execution' THEN
    PERFORM roar.execution_totals_recompute(ARRAY[NEW.object], ARRAY[NEW.action], ARRAY[NEW.role]);
  END IF;
  RETURN NULL;
END
$$;

CREATE FUNCTION roar.execution_totals_truncate() RETURNS trigger
LANGUAGE plpgsql
SECURITY DEFINER
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM roar.execution_totals_fire(TG_RELID, false);  -- checks the table
  TRUNCATE roar.execution_totals;
  RETURN NULL;
END
$$;

CREATE TRIGGER observations_execution_totals_insert AFTER INSERT ON roar.observations
  REFERENCING NEW TABLE AS new_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.execution_totals_add_rows();
CREATE TRIGGER observations_execution_totals_delete AFTER DELETE ON roar.observations
  REFERENCING OLD TABLE AS old_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.execution_totals_recompute_deleted();
CREATE TRIGGER observations_execution_totals_insert_row AFTER INSERT ON roar.observations
  FOR EACH ROW WHEN (NEW.source = 'execution') EXECUTE FUNCTION roar.execution_totals_add_row();
ALTER TABLE roar.observations ENABLE REPLICA TRIGGER observations_execution_totals_insert_row;
CREATE TRIGGER observations_execution_totals_change_row AFTER UPDATE OR DELETE ON roar.observations
  FOR EACH ROW EXECUTE FUNCTION roar.execution_totals_recompute_row();
ALTER TABLE roar.observations ENABLE REPLICA TRIGGER observations_execution_totals_change_row;
CREATE TRIGGER observations_execution_totals_truncate AFTER TRUNCATE ON roar.observations
  FOR EACH STATEMENT EXECUTE FUNCTION roar.execution_totals_truncate();
ALTER TABLE roar.observations ENABLE ALWAYS TRIGGER observations_execution_totals_truncate;

-- Statements are read through an index of their own: the read model's
-- per-object query no longer reads (and filters away) every execution of the
-- objects it asks for.
CREATE INDEX observations_statements_newest
  ON roar.observations (object, action, role, site, source, observed_at DESC, id DESC)
  WHERE source <> 'execution';

-- The newest of each statement (006's rule) and, for executions, the totals:
-- one indexed row per cell.
CREATE OR REPLACE VIEW roar.current_evidence AS
SELECT object, action, role, source, score, weight,
       score * score AS mean_square, 1::bigint AS observations, observed_at
  FROM (SELECT DISTINCT ON (object, action, role, site, source)
               object, action, role, source, score, weight, observed_at
          FROM roar.observations
         WHERE source <> 'execution'
         ORDER BY object, action, role, site, source, observed_at DESC, id DESC) newest
UNION ALL
SELECT object, action, role, 'execution'::text AS source,
       weighted_score / weight  AS score,
       weight,
       weighted_square / weight AS mean_square,
       observations,
       newest                   AS observed_at
  FROM roar.execution_totals;

-- roar.facts (006) over the same rows: the same figures, without reading
-- every execution. Σ w s² of a folded row is its weight × mean square.
CREATE OR REPLACE VIEW roar.facts AS
SELECT object, action, role,
       sum(score * weight) / sum(weight)        AS score,
       (1 - power(2::double precision, -sum(weight)))
         * greatest(0::double precision,
                    1 - 4 * greatest(0::double precision,
                                     sum(weight * mean_square) / sum(weight)
                                     - power(sum(score * weight) / sum(weight), 2)))
                                                AS confidence,
       sum(weight)                              AS total_weight,
       sum(observations)::bigint                AS observation_count,
       array_agg(DISTINCT source ORDER BY source) AS sources,
       max(observed_at)                         AS last_observed
  FROM roar.current_evidence
 GROUP BY object, action, role;

DO $grants$
BEGIN
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_reader') THEN
    GRANT SELECT ON roar.execution_totals TO roar_reader;
  END IF;
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_admin') THEN
    GRANT EXECUTE ON FUNCTION roar.rebuild_execution_totals() TO roar_admin;
  END IF;
END
$grants$;
REVOKE ALL ON FUNCTION roar.execution_totals_recompute(text[], text[], text[]),
  roar.rebuild_execution_totals(), roar.execution_totals_add_rows(),
  roar.execution_totals_add_row(), roar.execution_totals_recompute_deleted(),
  roar.execution_totals_recompute_row(), roar.execution_totals_truncate() FROM PUBLIC;
