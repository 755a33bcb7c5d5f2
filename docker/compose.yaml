# docker compose -f docker/compose.yaml up --build
services:
  clausal:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - clausal-data:/data
    environment:
      # Set a token to require `Authorization: Bearer <token>` on the API.
      CLAUSAL_TOKEN: ${CLAUSAL_TOKEN:-}
    restart: unless-stopped
volumes:
  clausal-data:
