-- 008_execution_evidence: the current evidence of each cell as the read
-- model loads it, with every execution outcome of a cell folded into one row.
-- The belief rule (006_calibrated_knowledge.sql) counts every execution, and
-- needs of them only their total weight, weighted mean score and weighted
-- mean square score, their number and the newest time: so a cell executed a
-- million times loads as one row, not a million (same belief, the same
-- figures roar.facts computes).
CREATE VIEW roar.current_evidence AS
SELECT object, action, role, source, score, weight,
       score * score AS mean_square, 1::bigint AS observations, observed_at
  FROM roar.current_observations
 WHERE source <> 'execution'
UNION ALL
SELECT object, action, role, 'execution'::text AS source,
       sum(weight * score) / sum(weight)         AS score,
       sum(weight)                               AS weight,
       sum(weight * score * score) / sum(weight) AS mean_square,
       count(*)                                  AS observations,
       max(observed_at)                          AS observed_at
  FROM roar.observations
 WHERE source = 'execution'
 GROUP BY object, action, role;

DO $grants$
BEGIN
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_reader') THEN
    GRANT SELECT ON roar.current_evidence TO roar_reader;
  END IF;
END
$grants$;
