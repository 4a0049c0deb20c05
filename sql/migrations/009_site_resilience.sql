-- 009_site_resilience: sites that survive restarts, races and rebuilds.
--
-- * Subscriptions no longer use disable_on_error (in PostgreSQL 15 it also
--   fires when the peer's connection drops): roar-server stops a
--   subscription itself when a peer's row cannot be applied, and records why
--   in roar.site_stops until it is resumed.
-- * A peer's predicate definition is inserted with ON CONFLICT DO NOTHING,
--   so a concurrent local definition never fails the apply worker; a
--   definition not taken because this site holds another is recorded in
--   roar.predicate_conflicts.
-- * Observation ids start at this database's incarnation (its creation time
--   in seconds × 10^9): a site rebuilt under the same name writes ids that no
--   earlier incarnation of it used, so its peers accept its rows.

-- A fresh incarnation: ids above any an earlier database of this site gave
-- (an earlier incarnation would need 10^9 observations per second of its
-- life to reach them). On an existing database ids jump forward once.
SELECT setval('roar.observation_id_seq',
              greatest((SELECT last_value FROM roar.observation_id_seq),
                       extract(epoch FROM clock_timestamp())::bigint * 1000000000));

-- Subscriptions that roar-server stopped because a row of the peer could not
-- be applied here (a constraint of this site, a missing column...). A row
-- stays until the subscription is enabled again (roar sites resume, or
-- ALTER SUBSCRIPTION ... ENABLE).
CREATE TABLE roar.site_stops (
  subscription text PRIMARY KEY,
  sqlstate     text NOT NULL,
  error        text NOT NULL,
  stopped_at   timestamptz NOT NULL DEFAULT now()
);

-- Peers' predicate definitions that this site did not take because it holds
-- another definition of that (action, role) or name (the first definition a
-- site holds wins). roar.sites_conflicts shows those that still differ.
CREATE TABLE roar.predicate_conflicts (
  offered_site text NOT NULL,
  action       text NOT NULL,
  role         text NOT NULL,
  name         text NOT NULL,
  seen_at      timestamptz NOT NULL DEFAULT now(),
  PRIMARY KEY (offered_site, action, role, name)
);

CREATE OR REPLACE FUNCTION roar.accept_replicated_predicate() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  -- The insert below fires this trigger again: let it through.
  IF pg_trigger_depth() > 1 THEN
    RETURN NEW;
  END IF;
  INSERT INTO roar.actions (name) VALUES (NEW.action) ON CONFLICT DO NOTHING;
  INSERT INTO roar.roles (name) VALUES (NEW.role) ON CONFLICT DO NOTHING;
  -- ON CONFLICT waits for a concurrent local definition and then does
  -- nothing, where a plain insert would fail the apply worker.
  INSERT INTO roar.predicates (action, role, name, defined_at, site)
    VALUES (NEW.action, NEW.role, NEW.name, NEW.defined_at, NEW.site)
    ON CONFLICT DO NOTHING;
  IF NOT FOUND AND NOT EXISTS (
      SELECT 1 FROM roar.predicates
       WHERE action = NEW.action AND role = NEW.role AND name = NEW.name) THEN
    INSERT INTO roar.predicate_conflicts (offered_site, action, role, name)
      VALUES (NEW.site, NEW.action, NEW.role, NEW.name)
      ON CONFLICT (offered_site, action, role, name) DO UPDATE SET seen_at = now();
    RAISE WARNING 'roar: predicate_conflict: site % defines % as (%, %), this site holds another definition',
      NEW.site, NEW.name, NEW.action, NEW.role;
  END IF;
  RETURN NULL;
END
$$;

-- Marks a subscription's new start in the server log ("roar: subscription
-- "NAME" created|resumed"): roar-server reads the workers' errors from the
-- log, and forgets those logged before the mark.
CREATE FUNCTION roar.log_site_event(subscription text, event text) RETURNS void
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  RAISE LOG 'roar: subscription "%" %', subscription, event;
END
$$;
REVOKE EXECUTE ON FUNCTION roar.log_site_event(text, text) FROM PUBLIC;

-- The conflicts that still hold: the peer's definition and the one this site
-- holds (and serves) for the same (action, role) or name.
CREATE VIEW roar.sites_conflicts AS
SELECT c.offered_site, c.name AS offered_name, c.action AS offered_action,
       c.role AS offered_role, c.seen_at,
       p.site AS held_site, p.name AS held_name, p.action AS held_action, p.role AS held_role
  FROM roar.predicate_conflicts c
  JOIN roar.predicates p
    ON (p.action = c.action AND p.role = c.role) OR p.name = c.name
 WHERE (p.action, p.role, p.name) IS DISTINCT FROM (c.action, c.role, c.name);

-- Subscriptions of sites made before this migration: off with
-- disable_on_error, and on again if it stopped them: a disabled one that has
-- met errors (one disabled by hand without any stays disabled; a row that
-- really cannot be applied is stopped again by roar-server, with its error).
DO $subs$
DECLARE
  s record;
BEGIN
  FOR s IN SELECT p.subname, p.subenabled,
                  coalesce(st.apply_error_count + st.sync_error_count, 0) > 0 AS errors
             FROM pg_subscription p
             LEFT JOIN pg_stat_subscription_stats st ON st.subid = p.oid
            WHERE p.subname LIKE 'roar_peer_%' AND p.subdisableonerr
              AND p.subdbid = (SELECT oid FROM pg_database WHERE datname = current_database())
  LOOP
    EXECUTE format('ALTER SUBSCRIPTION %I SET (disable_on_error = false)', s.subname);
    IF NOT s.subenabled AND s.errors THEN
      EXECUTE format('ALTER SUBSCRIPTION %I ENABLE', s.subname);
    END IF;
  END LOOP;
END
$subs$;

-- The state of every peer, with why it was stopped.
CREATE OR REPLACE VIEW roar.sites AS
SELECT substr(s.subname, 11) AS site,
       s.subenabled AS enabled,
       st.received_lsn,
       st.latest_end_lsn,
       st.last_msg_receipt_time,
       st.latest_end_time,
       coalesce(ss.apply_error_count, 0) AS apply_errors,
       coalesce(ss.sync_error_count, 0) AS sync_errors,
       s.subslotname AS slot,
       stop.sqlstate AS stop_sqlstate,
       stop.error AS stop_error,
       stop.stopped_at
  FROM pg_subscription s
  LEFT JOIN pg_stat_subscription st ON st.subid = s.oid AND st.relid IS NULL
  LEFT JOIN pg_stat_subscription_stats ss ON ss.subid = s.oid
  LEFT JOIN roar.site_stops stop ON stop.subscription = s.subname AND NOT s.subenabled
 WHERE s.subname LIKE 'roar_peer_%'
   AND s.subdbid = (SELECT oid FROM pg_database WHERE datname = current_database());

DO $grants$
BEGIN
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_reader') THEN
    GRANT SELECT ON roar.site_stops, roar.predicate_conflicts, roar.sites_conflicts
      TO roar_reader;
  END IF;
END
$grants$;
