# Two ROAR sites, each PostgreSQL 15 + roar-server, sharing their evidence by
# PostgreSQL logical replication (each subscribes to the other's publication).
#   docker compose up --build
#   docker compose exec roar-a roar sites list
#   docker compose exec roar-a roar observe spoon stir with 1 --source execution
#   docker compose exec roar-b roar affordances spoon     # arrives from site-a
# Passwords here are examples: replace them (or use Docker secrets) in earnest.
x-postgres: &postgres
  image: postgres:15
  # The server log, with each error's SQLSTATE (%e), in the data volume's log/
  # directory: roar-server reads it (--pg-log) for the subscriptions' errors.
  command: ["postgres", "-c", "wal_level=logical", "-c", "max_wal_senders=10",
            "-c", "max_replication_slots=10", "-c", "logging_collector=on",
            "-c", "log_filename=postgresql.log", "-c", "log_line_prefix=%m [%p] %e "]
  healthcheck:
    test: ["CMD-SHELL", "pg_isready -U roar -d roar"]
    interval: 2s
    timeout: 3s
    retries: 30

x-roar: &roar
  image: roar:local
  restart: unless-stopped
  healthcheck:
    test: ["CMD", "/usr/local/bin/roar", "health"]
    interval: 2s
    timeout: 3s
    retries: 30

services:
  pg-a:
    <<: *postgres
    environment:
      POSTGRES_USER: roar
      POSTGRES_PASSWORD: admin-a
      POSTGRES_DB: roar
    volumes:
      - pgdata-a:/var/lib/postgresql/data

  pg-b:
    <<: *postgres
    environment:
      POSTGRES_USER: roar
      POSTGRES_PASSWORD: admin-b
      POSTGRES_DB: roar
    volumes:
      - pgdata-b:/var/lib/postgresql/data

  roar-a:
    <<: *roar
    build: .
    command: ["--db", "postgresql://roar:admin-a@pg-a:5432/roar", "--site", "site-a",
              "--pg-log", "/pg-a/log/postgresql.log"]
    volumes:
      - pgdata-a:/pg-a:ro
    environment:
      ROAR_REPLICATION_PASSWORD: replicate-a
    depends_on:
      pg-a:
        condition: service_healthy
    ports:
      - "50051:50051"

  roar-b:
    <<: *roar
    command: ["--db", "postgresql://roar:admin-b@pg-b:5432/roar", "--site", "site-b",
              "--pg-log", "/pg-b/log/postgresql.log"]
    volumes:
      - pgdata-b:/pg-b:ro
    environment:
      ROAR_REPLICATION_PASSWORD: replicate-b
    depends_on:
      pg-b:
        condition: service_healthy
      roar-a:
        condition: service_started
    ports:
      - "50052:50051"

  # One-shot jobs wiring the sites: each subscribes to the other's evidence.
  peer-a-to-b:
    image: roar:local
    entrypoint: ["/usr/local/bin/roar"]
    command: ["--server", "roar-a:50051", "sites", "add", "site-b",
              "--dsn", "host=pg-b port=5432 dbname=roar user=roar_replication password=replicate-b"]
    depends_on:
      roar-a:
        condition: service_healthy
      roar-b:
        condition: service_healthy
    restart: "no"

  peer-b-to-a:
    image: roar:local
    entrypoint: ["/usr/local/bin/roar"]
    command: ["--server", "roar-b:50051", "sites", "add", "site-a",
              "--dsn", "host=pg-a port=5432 dbname=roar user=roar_replication password=replicate-a"]
    depends_on:
      roar-a:
        condition: service_healthy
      roar-b:
        condition: service_healthy
    restart: "no"

volumes:
  pgdata-a:
  pgdata-b:
