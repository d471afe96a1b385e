#!/usr/bin/env bash
# schemathesis against a fresh `urmotion serve` on a free port: every operation of the served
# /openapi.json, every check but response times (tests check behaviour, not wall time),
# bounded by schemathesis.toml. Exits non-zero on any failure, and
# if the server stopped answering afterwards.
#   usage: tests/schemathesis/run.sh [URMOTION_BIN] [SCHEMATHESIS]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin="${1:-$here/../../target/debug/urmotion}"
schemathesis="${2:-schemathesis}"
log="$(mktemp)"
# The simulated arm at 25 Hz and 400x real time, so `?wait=true` moves of up to 600 s end within
# seconds (a move is dry-run to its end before it is accepted, one step per tick).
"$bin" serve --http 127.0.0.1:0 --grpc 127.0.0.1:0 --rate 25 --time-scale 400 >"$log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; rm -f "$log"' EXIT
base=""
for _ in $(seq 100); do
  base="$(sed -n 's/^urmotion listening on //p' "$log")"
  [ -n "$base" ] && break
  sleep 0.1
done
[ -n "$base" ] || { echo "urmotion serve did not start:"; cat "$log"; exit 1; }
echo "schemathesis against $base"
# `--checks all` would add a 10 s response-time limit; every other check, named:
checks=not_a_server_error,status_code_conformance,content_type_conformance,response_headers_conformance
checks+=,response_schema_conformance,negative_data_rejection,positive_data_acceptance,missing_required_header
checks+=,unsupported_method,allow_header_conformance,use_after_free,ensure_resource_availability,ignored_auth
(cd "$here" && "$schemathesis" run "$base/openapi.json" --checks "$checks")
curl -fsS "$base/v1/health" >/dev/null || { echo "the server stopped answering"; exit 1; }
echo "the server still answers"
