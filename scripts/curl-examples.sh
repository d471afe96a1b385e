#!/usr/bin/env bash
# The README's curl examples, run in order against a server (CI runs this: tests/serve.rs).
# Usage: scripts/curl-examples.sh [BASE_URL]   (default http://127.0.0.1:8080)
set -euo pipefail
BASE=${1:-http://127.0.0.1:8080}
expect() { grep -q -- "$1" <<<"$2" || { echo "expected '$1' in:"; echo "$2"; exit 1; }; }

echo "# health"
out=$(curl -s "$BASE/v1/health")
echo "$out"; expect '"status":"ok"' "$out"

echo "# a move, answered when it has ended"
out=$(curl -s -X POST "$BASE/v1/robots/ur10/moves?wait=true" \
  -H 'Content-Type: application/json' \
  -d '{"target": {"position": [-0.5, -0.3, 0.6]}, "duration": 2}')
echo "$out"; expect '"phase":"succeeded"' "$out"

echo "# watch the arm: state samples and move events (Server-Sent Events), 2 s of them"
out=$(curl -s -N --max-time 2 "$BASE/v1/robots/ur10/events?rate=5" || true)
echo "$out" | head -n 4 | cut -c 1-160; expect 'event: state' "$out"

echo "# a dry run: the predicted path, peak joint speeds against limits; nothing moves"
out=$(curl -s -X POST "$BASE/v1/robots/ur10/moves" \
  -H 'Content-Type: application/json' \
  -d '{"target": {"position": [-0.9, -0.2, 0.3], "rotation_vector": [0, 3.14, 0]}, "duration": 0.5, "dry_run": true}')
echo "$out" | cut -c 1-400; expect '"peak_joint_speed"' "$out"; expect '"joint_speed_limit"' "$out"

echo "# start a move, then stop it"
out=$(curl -s -X POST "$BASE/v1/robots/ur10/moves" \
  -H 'Content-Type: application/json' \
  -d '{"target": {"position": [-0.7, -0.2, 0.5]}, "duration": 4}')
echo "$out"; expect '"phase":"accepted"' "$out"
out=$(curl -s -X POST "$BASE/v1/robots/ur10/stop")
echo "$out"; expect '"stopped_move":' "$out"

echo "# a bad request and its answer"
out=$(curl -s -i -X POST "$BASE/v1/robots/ur10/moves" \
  -H 'Content-Type: application/json' \
  -d '{"target": {"position": [1, 2]}, "duration": 2}')
echo "$out"; expect 'HTTP/1.1 422' "$out"; expect 'application/problem+json' "$out"; expect '"field":"target.position"' "$out"
