-- 003_tokens: bearer tokens for the gRPC API.
--
-- A token is a random secret handed out once; only its SHA-256 is stored.
-- Its role decides what it may do: `reader` queries, `writer` also records
-- evidence and features, `admin` also administers (sites, predicates,
-- models, tokens). Tokens are site-local: they are not published to peers.
CREATE TABLE roar.tokens (
  id          bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  name        text NOT NULL
              CONSTRAINT tokens_name_valid CHECK (name ~ '^[A-Za-z0-9_.@-]{1,100}$'),
  role        text NOT NULL
              CONSTRAINT tokens_role_known CHECK (role IN ('reader', 'writer', 'admin')),
  hash        bytea NOT NULL UNIQUE
              CONSTRAINT tokens_hash_sha256 CHECK (length(hash) = 32),
  created_at  timestamptz NOT NULL DEFAULT now(),
  revoked_at  timestamptz
);
-- One live token per name; a revoked name may be reused.
CREATE UNIQUE INDEX tokens_live_name ON roar.tokens (name) WHERE revoked_at IS NULL;

-- Creates a token and returns its secret (shown once, never stored):
--   SELECT roar.create_token('writer', 'robot-1');
-- 'roar_' and 64 hex digits from two random UUIDs (244 random bits).
CREATE FUNCTION roar.create_token(token_role text, token_name text) RETURNS text
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
DECLARE
  secret text := 'roar_' || replace(gen_random_uuid()::text, '-', '')
                         || replace(gen_random_uuid()::text, '-', '');
BEGIN
  INSERT INTO roar.tokens (name, role, hash)
    VALUES (token_name, token_role, sha256(convert_to(secret, 'UTF8')));
  RETURN secret;
END
$$;

-- Revokes the live token of that name; returns whether there was one:
--   SELECT roar.revoke_token('robot-1');
CREATE FUNCTION roar.revoke_token(token_name text) RETURNS boolean
LANGUAGE sql
SET search_path = pg_catalog, pg_temp
AS $$
  WITH revoked AS (
    UPDATE roar.tokens SET revoked_at = now()
     WHERE name = token_name AND revoked_at IS NULL
    RETURNING 1)
  SELECT EXISTS (SELECT 1 FROM revoked);
$$;

-- Only administrators see token hashes.
DO $grants$
BEGIN
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_reader') THEN
    REVOKE ALL ON roar.tokens FROM roar_reader;
  END IF;
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'roar_admin') THEN
    GRANT SELECT, INSERT, UPDATE ON roar.tokens TO roar_admin;
    GRANT EXECUTE ON FUNCTION roar.create_token(text, text), roar.revoke_token(text)
      TO roar_admin;
  END IF;
END
$grants$;
REVOKE EXECUTE ON FUNCTION roar.create_token(text, text), roar.revoke_token(text) FROM PUBLIC;

-- Servers reload their tokens when told (LISTEN roar_tokens), not by polling.
CREATE FUNCTION roar.notify_tokens() RETURNS trigger
LANGUAGE plpgsql
SET search_path = pg_catalog, pg_temp
AS $$
BEGIN
  PERFORM pg_notify('roar_tokens', '');
  RETURN NULL;
END
$$;
CREATE TRIGGER tokens_changed AFTER INSERT OR UPDATE OR DELETE ON roar.tokens
  FOR EACH STATEMENT EXECUTE FUNCTION roar.notify_tokens();
