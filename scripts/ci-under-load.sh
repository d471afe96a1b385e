#!/usr/bin/env bash
# The whole of .ci/run, once, under a bounded background CPU load on every core (issue 32,
# item 2), then a report: wall time, each stage's time, the tests that failed, the tests that
# were retried, and .ci/run's exit status.
#
# Usage: scripts/ci-under-load.sh [--duty PCT] [--minutes N] [--log DIR]
#   --duty PCT    load per core: one busy loop per core (nproc of them), each spinning PCT ms
#                 of every 100 ms and sleeping the rest (default 50; 0 runs no load: a baseline)
#   --minutes N   safety stop: each busy loop ends by itself after N minutes (default 120)
#   --log DIR     where the log and the report go (default target/ci-under-load/)
#   --tests-only  only .ci/run's stages that run tests (URMOTION_CI_TESTS_ONLY=1: no
#                 formatting, lint, README table or fuzzing stage)
#
# The busy loops run at this script's priority (nice 0 from an ordinary shell; the report
# says which) and are killed by an EXIT trap when the script ends (Ctrl-C stops the suite and
# the load; a TERM sent to this script alone takes effect when .ci/run ends; after a SIGKILL
# the loops still end by themselves after --minutes). The whole output of
# .ci/run is saved in DIR/ci-DATE.log; the report is printed and saved in DIR/ci-DATE.report.
# .ci/run stops at its first failing stage (its `cargo test` runs every test binary,
# --no-fail-fast), so a failing stage hides the stages after it. Exits with .ci/run's exit status.
# URMOTION_CI=PATH runs PATH instead of .ci/run (to try this script out on a stub).
set -euo pipefail

usage() { sed -n '2,/^set /s/^# \{0,1\}//p' "$0"; }
duty=50
minutes=120
log_dir=""
while (($#)); do
  case "$1" in
    --duty) duty="${2:?--duty needs a percentage}"; shift 2 ;;
    --minutes) minutes="${2:?--minutes needs a number}"; shift 2 ;;
    --log) log_dir="${2:?--log needs a directory}"; shift 2 ;;
    --tests-only) export URMOTION_CI_TESTS_ONLY=1; shift ;;
    -h | --help) usage; exit 0 ;;
    *) echo "unknown argument: $1" >&2; usage >&2; exit 2 ;;
  esac
done
[[ "$duty" =~ ^(100|[1-9]?[0-9])$ ]] || { echo "--duty takes a percentage, 0 to 100" >&2; exit 2; }
[[ "$minutes" =~ ^[1-9][0-9]*$ ]] || { echo "--minutes takes a whole number above 0" >&2; exit 2; }

root="$(cd "$(dirname "$0")/.." && pwd)"
log_dir="${log_dir:-$root/target/ci-under-load}"
mkdir -p "$log_dir"
log_dir="$(cd "$log_dir" && pwd)"
cd "$root"
ci="${URMOTION_CI:-$root/.ci/run}"
stamp="$(date +%Y%m%d-%H%M%S)"
log="$log_dir/ci-$stamp.log"
report="$log_dir/ci-$stamp.report"

# The load: one process per core, each a loop of duty% busy spin and the rest of 100 ms asleep.
cores="$(nproc)"
spin='import sys, time
busy, period = int(sys.argv[1]) / 100 * 0.1, 0.1
while True:
    start = time.monotonic()
    while time.monotonic() - start < busy:
        pass
    time.sleep(max(0.0, start + period - time.monotonic()))'
load_pids=()
stop_load() {
  local pid
  for pid in "${load_pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${load_pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  load_pids=()
}
trap stop_load EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
if ((duty > 0)); then
  for ((i = 0; i < cores; i++)); do
    timeout "${minutes}m" python3 -c "$spin" "$duty" &
    load_pids+=("$!")
  done
fi
load_desc="$cores busy loops at $duty % duty, nice $(nice), for at most $minutes min"
[[ -z "${URMOTION_CI_TESTS_ONLY:-}" ]] || load_desc+="; test stages only"
((duty > 0)) || load_desc="no load (--duty 0)"
echo "== under load: $load_desc; log $log"

start="$(date +%s)"
set +e
"$ci" 2>&1 | tee "$log"
rc="${PIPESTATUS[0]}"
set -e
wall=$(($(date +%s) - start))
load_note=""
((duty == 0)) || load_note="; held to the end"
((duty == 0 || wall < minutes * 60)) || load_note="; stopped by itself after $minutes min, before the end"
stop_load

# Stage times from .ci/run's `-- NAME took N s` lines; failures from cargo test
# (`test NAME ... FAILED`, after the `Running BINARY` line that names the binary), pytest -q's
# summary (`FAILED`/`ERROR path.py::...`), node --test's TAP (`not ok N - NAME`) and the fuzz
# stage (`fuzz target NAME failed:`), each under the stage it happened in.
mapfile -t stages < <(awk '/^-- .* took [0-9]+ s$/ {
  n = $(NF - 1); printf "%6d s  %s\n", n, substr($0, 4, length($0) - 3 - length(" took " n " s")) }' "$log")
mapfile -t failed < <(awk '
  /^== / { stage = substr($0, 4); sub(/[:(].*/, "", stage); sub(/ +$/, "", stage) }
  /^ *Running / { bin = ($2 == "unittests" ? $3 : $2) }
  /^ *Doc-tests / { bin = "doc-tests " $2 }
  /^test .* \.\.\. FAILED$/ { t = substr($0, 6); sub(/ \.\.\. FAILED$/, "", t); print stage ": cargo test " bin ": " t }
  /^(FAILED|ERROR) / && $2 ~ /\.py/ { print stage ": pytest: " $0 }
  /^[ \t]*not ok [0-9]+ - / { t = $0; sub(/^[ \t]*not ok [0-9]+ - /, "", t); print stage ": node --test: " t }
  /^fuzz target .* failed:$/ { print stage ": " $3 }' "$log")
mapfile -t retried < <(grep -E '^[[:space:]]*(TRY [0-9]+ |FLAKY )' "$log" || true)
failed_stage="$(awk '/^== / { s = substr($0, 4) } END { print s }' "$log")"

{
  echo
  echo "== ci-under-load report, $(date '+%Y-%m-%d %H:%M'), commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
  echo "load: $load_desc$load_note; load average at the end: $(cut -d ' ' -f 1-3 /proc/loadavg)"
  echo "wall time: $wall s"
  echo "stages (${#stages[@]}):"
  if ((${#stages[@]})); then printf '  %s\n' "${stages[@]}"; fi
  echo "failed tests (${#failed[@]}):"
  if ((${#failed[@]})); then printf '  %s\n' "${failed[@]}"; else echo "  none"; fi
  echo "retried tests (${#retried[@]}):"
  if ((${#retried[@]})); then
    printf '  %s\n' "${retried[@]}"
  else
    echo "  none can be retried here: .ci/run runs cargo test, which does not retry (cargo-nextest is not used)"
  fi
  if ((rc == 0)); then echo "exit: 0"; else echo "exit: $rc, in stage: ${failed_stage:-(none started)}"; fi
  echo "log: $log"
} | tee "$report"
exit "$rc"
