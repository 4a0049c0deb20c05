-- 012_cell_changes: new evidence names the cells it changed, not only the
-- object, so that the read model reloads those cells and not the whole
-- object. Before, a batch of 100 observations of 100 objects made the change
-- feed read every cell of the 100 objects (2,000-4,000 rows at 20-40 cells
-- an object); now it reads the 100 cells.
--
-- New payload on channel 'roar_changes' (010 lists the others):
--   cell:<object>␟<action>␟<role>   (␟ is U+001F, which no name may hold:
--                                    001 and 007 refuse control characters)
--     new evidence of that one cell was inserted.
--
-- Inserts notify per cell when one statement adds at most 10,000 rows, and
-- per object (facts:<object>, 010's rule, which falls back to a reload over
-- 10,000 objects) when it adds more: a COPY of a million rows stays one
-- reload. UPDATE and DELETE keep notifying per object (an UPDATE may move a
-- row to another cell; both are rare and administrative). Replicated rows
-- notify their cell from the REPLICA row trigger.

CREATE FUNCTION roar.notify_inserted_cells() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
DECLARE
  cells text[];
BEGIN
  -- Over 10,000 rows (a COPY), per object without listing the cells first.
  IF (SELECT count(*) FROM (SELECT 1 FROM new_rows LIMIT 10001) r) > 10000 THEN
    PERFORM roar.notify_objects('facts', (SELECT array_agg(DISTINCT object::text) FROM new_rows));
    RETURN NULL;
  END IF;
  SELECT array_agg(DISTINCT object::text || chr(31) || action::text || chr(31) || role::text)
    INTO cells FROM new_rows;
  IF cells IS NULL THEN
    RETURN NULL;
  END IF;
  PERFORM pg_notify('roar_changes', 'cell:' || c) FROM unnest(cells) AS c;
  RETURN NULL;
END
$$;

CREATE FUNCTION roar.notify_inserted_cell() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM pg_notify('roar_changes',
                    'cell:' || NEW.object || chr(31) || NEW.action || chr(31) || NEW.role);
  RETURN NULL;
END
$$;

DROP TRIGGER observations_notify_insert ON roar.observations;
CREATE TRIGGER observations_notify_insert AFTER INSERT ON roar.observations
  REFERENCING NEW TABLE AS new_rows
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_inserted_cells();

-- 001's row trigger (notify_change, 'facts:<object>') served replicated rows
-- only since 010; its replacement names the cell.
DROP TRIGGER observations_notify ON roar.observations;
CREATE TRIGGER observations_notify AFTER INSERT ON roar.observations
  FOR EACH ROW EXECUTE FUNCTION roar.notify_inserted_cell();
ALTER TABLE roar.observations ENABLE REPLICA TRIGGER observations_notify;

-- The current evidence (roar.current_evidence, 011) of the given cells only,
-- each read through its index: a join with the view would evaluate the view
-- for every cell first (PostgreSQL does not push a join into its DISTINCT
-- ON). The same rows as the view for those cells (a cell named twice gives
-- its rows once); a test holds them to it (migrations_test,
-- CurrentEvidenceOfCellsEqualsTheView).
CREATE FUNCTION roar.current_evidence_of_cells(objects text[], actions text[], roles text[])
RETURNS TABLE (object text, action text, role text, source text, score double precision,
               weight double precision, mean_square double precision, observations bigint,
               observed_at timestamptz)
LANGUAGE sql STABLE
SET search_path = pg_catalog, pg_temp
AS $$
  SELECT n.object, n.action, n.role, n.source, n.score, n.weight, n.score * n.score,
         1::bigint, n.observed_at
    FROM (SELECT DISTINCT * FROM unnest(objects, actions, roles)) AS c(object, action, role)
   CROSS JOIN LATERAL (
         SELECT DISTINCT ON (o.site, o.source)
                o.object::text AS object, o.action::text AS action, o.role::text AS role,
                o.source, o.score, o.weight, o.observed_at
           FROM roar.observations o
          WHERE o.object = c.object AND o.action = c.action AND o.role = c.role
            AND o.source <> 'execution'
          ORDER BY o.site, o.source, o.observed_at DESC, o.id DESC) n
  UNION ALL
  SELECT t.object::text, t.action::text, t.role::text, 'execution'::text,
         t.weighted_score / t.weight, t.weight, t.weighted_square / t.weight,
         t.observations, t.newest
    FROM (SELECT DISTINCT * FROM unnest(objects, actions, roles)) AS c(object, action, role)
    JOIN roar.execution_totals t
      ON t.object = c.object AND t.action = c.action AND t.role = c.role
$$;

DO $grants$
BEGIN
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_reader') THEN
    GRANT EXECUTE ON FUNCTION roar.current_evidence_of_cells(text[], text[], text[]) TO roar_reader;
  END IF;
END
$grants$;
