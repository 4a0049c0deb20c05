-- 006_calibrated_knowledge: one confidence scale for facts and predictions,
-- and a promotion gate that can say no.
--
-- The belief rule, new form. The current observations of a cell are, for
-- each (site, source) of a statement (manual, domain, text, import), its
-- newest one — a restatement replaces, an import run twice is the same
-- evidence — and every execution outcome: each execution is one more trial.
-- Then, with w_i the weights and s_i the scores of the current observations,
--   score      = Σ w_i s_i / Σ w_i                          (weighted mean)
--   confidence = (1 − 2^(−Σ w_i)) × (1 − 4 × var)            (amount × consistency)
-- where var = Σ w_i s_i² / Σ w_i − score² is the weighted variance of the
-- scores (at most 1/4): agreeing evidence keeps the whole amount term,
-- evidence split half and half has no confidence at all. The server's read
-- model computes exactly the same (server/src/belief.cc).
CREATE OR REPLACE VIEW roar.current_observations AS
SELECT newest.site, newest.id, newest.object, newest.action, newest.role, newest.score,
       newest.weight, newest.source, newest.author, newest.observed_at
  FROM (SELECT DISTINCT ON (object, action, role, site, source)
               site, id, object, action, role, score, weight, source, author, observed_at
          FROM roar.observations
         WHERE source <> 'execution'
         ORDER BY object, action, role, site, source, observed_at DESC, id DESC) newest
UNION ALL
SELECT site, id, object, action, role, score, weight, source, author, observed_at
  FROM roar.observations
 WHERE source = 'execution';

CREATE OR REPLACE VIEW roar.facts AS
SELECT object, action, role,
       sum(score * weight) / sum(weight)        AS score,
       (1 - power(2::double precision, -sum(weight)))
         * greatest(0::double precision,
                    1 - 4 * greatest(0::double precision,
                                     sum(weight * score * score) / sum(weight)
                                     - power(sum(score * weight) / sum(weight), 2)))
                                                AS confidence,
       sum(weight)                              AS total_weight,
       count(*)                                 AS observation_count,
       array_agg(DISTINCT source ORDER BY source) AS sources,  -- which sources, once each
       max(observed_at)                         AS last_observed
  FROM roar.current_observations
 GROUP BY object, action, role;

-- A job that had too little evidence to judge a model ends 'skipped' (the
-- reason in its error column); nothing was stored or promoted.
ALTER TABLE roar.training_jobs DROP CONSTRAINT training_jobs_state_known;
ALTER TABLE roar.training_jobs ADD CONSTRAINT training_jobs_state_known
  CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled', 'skipped'));

-- The reliability diagram of a model's held-out cells and of the base rate
-- per column: {"model": [bins], "base_rate": [bins]}, each bin
-- {lower, upper, mean_predicted, observed_rate, weight, count}. Its
-- log-loss, Brier score and ECE, and the base rate's, are in metrics.
ALTER TABLE roar.models ADD COLUMN calibration jsonb NOT NULL DEFAULT '{}';
