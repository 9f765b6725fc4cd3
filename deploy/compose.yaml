# A local fleet: PostgreSQL and two replicas sharing it, behind no proxy (each replica on its own
# port). Any replica accepts a job; either runs its tasks.
#   docker compose -f deploy/compose.yaml up --build
#   curl -s localhost:8081/v1/jobs -H 'content-type: application/json' -d @examples/requests/job-codesign.json
#   curl -s localhost:8082/v1/jobs/ID
# What both replicas share: the image, and as in deploy/kubernetes.yaml a read-only root file
# system (the image's /data volume stays writable), no privilege escalation, no capabilities.
x-replica: &replica
  image: sdmc-codesign:local
  read_only: true
  security_opt: ["no-new-privileges:true"]
  cap_drop: [ALL]
  depends_on:
    postgres:
      condition: service_healthy
services:
  postgres:
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: sdmc
      POSTGRES_PASSWORD: sdmc
      POSTGRES_DB: sdmc
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "sdmc"]
      interval: 2s
      timeout: 2s
      retries: 30
    volumes:
      - jobs:/var/lib/postgresql/data
  # The image is built once, by replica-a, and run by both: replica-b never pulls or builds it.
  replica-a:
    <<: *replica
    build:
      context: ..
    environment:
      SDMC_DATABASE_URL: postgres://sdmc:sdmc@postgres:5432/sdmc
      SDMC_REPLICA_ID: replica-a
      SDMC_JOB_WORKERS: "1"
    ports:
      - "127.0.0.1:8081:8080"
  replica-b:
    <<: *replica
    pull_policy: never
    environment:
      SDMC_DATABASE_URL: postgres://sdmc:sdmc@postgres:5432/sdmc
      SDMC_REPLICA_ID: replica-b
      SDMC_JOB_WORKERS: "1"
    ports:
      - "127.0.0.1:8082:8080"
volumes:
  jobs:
