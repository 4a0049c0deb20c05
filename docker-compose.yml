# One ROAR site: PostgreSQL 15 and roar-server over it.
#   docker compose up --build
#   docker compose exec roar roar health
services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: roar
      POSTGRES_PASSWORD: roar
      POSTGRES_DB: roar
    command: ["postgres", "-c", "wal_level=logical"]
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U roar -d roar"]
      interval: 2s
      timeout: 3s
      retries: 30

  roar:
    build: .
    command: ["--db", "postgresql://roar:roar@postgres:5432/roar", "--site", "site-a"]
    depends_on:
      postgres:
        condition: service_healthy
    ports:
      - "50051:50051"
    restart: unless-stopped

volumes:
  pgdata:
