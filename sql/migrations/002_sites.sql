-- 002_sites: knowledge sharing between sites on PostgreSQL logical replication.
--
-- Each site publishes only its own evidence and predicate definitions (a row
-- filter on the local site name, inserts only), so nothing received is ever
-- published again and any number of sites can share without loops. Each site
-- subscribes to its peers (roar sites add / CREATE SUBSCRIPTION). Models and
-- predictions stay local: every site trains on all the evidence it holds.

-- Predicates carry the site that defined them, so that a site publishes its
-- own definitions only.
-- (Plain text for the publication's row filter, as observations.site.)
ALTER TABLE roar.predicates ADD COLUMN site text NOT NULL DEFAULT roar.local_site()
  CONSTRAINT predicates_site_valid CHECK (site <> '' AND length(site) <= 63);

-- Rows applied by replication (session_replication_role = replica) skip the
-- foreign-key checks; the entities they name are created here instead, and a
-- row already present (a peer re-added and copied again) is skipped.
CREATE FUNCTION roar.accept_replicated_observation() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  IF EXISTS (SELECT 1 FROM roar.observations WHERE site = NEW.site AND id = NEW.id) THEN
    RETURN NULL;
  END IF;
  -- Probing first is cheaper than an INSERT ... ON CONFLICT for the common
  -- case of a known entity.
  IF NOT EXISTS (SELECT 1 FROM roar.objects WHERE name = NEW.object) THEN
    INSERT INTO roar.objects (name) VALUES (NEW.object) ON CONFLICT DO NOTHING;
  END IF;
  IF NOT EXISTS (SELECT 1 FROM roar.actions WHERE name = NEW.action) THEN
    INSERT INTO roar.actions (name) VALUES (NEW.action) ON CONFLICT DO NOTHING;
  END IF;
  IF NOT EXISTS (SELECT 1 FROM roar.roles WHERE name = NEW.role) THEN
    INSERT INTO roar.roles (name) VALUES (NEW.role) ON CONFLICT DO NOTHING;
  END IF;
  RETURN NEW;
END
$$;
CREATE TRIGGER observations_accept_replicated BEFORE INSERT ON roar.observations
  FOR EACH ROW EXECUTE FUNCTION roar.accept_replicated_observation();
ALTER TABLE roar.observations ENABLE REPLICA TRIGGER observations_accept_replicated;

-- A peer's predicate definition is taken unless this site already names the
-- (action, role) or uses the name: the first definition a site holds wins.
CREATE FUNCTION roar.accept_replicated_predicate() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  IF EXISTS (SELECT 1 FROM roar.predicates
              WHERE (action = NEW.action AND role = NEW.role) OR name = NEW.name) THEN
    RETURN NULL;
  END IF;
  INSERT INTO roar.actions (name) VALUES (NEW.action) ON CONFLICT DO NOTHING;
  INSERT INTO roar.roles (name) VALUES (NEW.role) ON CONFLICT DO NOTHING;
  RETURN NEW;
END
$$;
CREATE TRIGGER predicates_accept_replicated BEFORE INSERT ON roar.predicates
  FOR EACH ROW EXECUTE FUNCTION roar.accept_replicated_predicate();
ALTER TABLE roar.predicates ENABLE REPLICA TRIGGER predicates_accept_replicated;

-- The publication peers subscribe to. roar-server sets the row filter to the
-- configured site name when it starts (ALTER PUBLICATION ... SET TABLE).
CREATE PUBLICATION roar_evidence
  FOR TABLE roar.observations WHERE (site = 'local'), roar.predicates WHERE (site = 'local')
  WITH (publish = 'insert');

-- The subscriptions to peers (named roar_peer_<site>) and how they are doing.
CREATE VIEW roar.sites AS
SELECT substr(s.subname, 11) AS site,
       s.subenabled AS enabled,
       st.received_lsn,
       st.latest_end_lsn,
       st.last_msg_receipt_time,
       st.latest_end_time,
       coalesce(ss.apply_error_count, 0) AS apply_errors,
       coalesce(ss.sync_error_count, 0) AS sync_errors,
       s.subslotname AS slot
  FROM pg_subscription s
  LEFT JOIN pg_stat_subscription st ON st.subid = s.oid AND st.relid IS NULL
  LEFT JOIN pg_stat_subscription_stats ss ON ss.subid = s.oid
 WHERE s.subname LIKE 'roar_peer_%'
   AND s.subdbid = (SELECT oid FROM pg_database WHERE datname = current_database());

-- The role peers connect as to read this site's publication: logical
-- replication and SELECT on the published tables (and the site name),
-- nothing else. It gets its
-- LOGIN and password from roar-server (--replication-password-file).
DO $roles$
DECLARE
  may_create boolean;
BEGIN
  SELECT rolsuper OR rolcreaterole INTO may_create FROM pg_roles WHERE rolname = current_user;
  IF may_create AND NOT EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_replication') THEN
    CREATE ROLE roar_replication NOLOGIN REPLICATION;
  END IF;
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_replication') THEN
    GRANT USAGE ON SCHEMA roar TO roar_replication;
    GRANT SELECT ON roar.observations, roar.predicates, roar.settings TO roar_replication;
  END IF;
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_reader') THEN
    GRANT SELECT ON roar.sites TO roar_reader;
  END IF;
END
$roles$;
