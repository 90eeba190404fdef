#!/usr/bin/env bash
# Every executable of the scenario suite runs briefly with its own defaults and writes valid
# outputs: metrics.csv with rows, summary.json with the common keys and the scenario's own.
set -euo pipefail
bin="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

check() {  # check NAME DIR KEY... : metrics rows and summary keys
  local name="$1" dir="$2"; shift 2
  [[ -s "$dir/metrics.csv" ]] || fail "$name: no metrics.csv"
  local rows; rows=$(($(wc -l < "$dir/metrics.csv") - 1))
  (( rows >= 3 )) || fail "$name: metrics.csv has $rows rows"
  python3 -c 'import json,sys; json.load(open(sys.argv[1]))' "$dir/summary.json" || fail "$name: summary.json invalid"
  for key in l2_error_initial l2_error_final packing "$@"; do
    grep -q "\"$key\"" "$dir/summary.json" || fail "$name: summary.json lacks $key"
  done
}

short=(--duration 0.5 --quiet)
"$bin/obstacles" "${short[@]}" --robots 200 --out "$out/obstacles"
check obstacles "$out/obstacles" stuck_final
head -1 "$out/obstacles/metrics.csv" | grep -Eq ',stuck(,|$)' || fail "obstacles: no stuck column"
"$bin/obstacles" "${short[@]}" --robots 200 --obstacle-layout pillars --out "$out/pillars"
check pillars "$out/pillars" stuck_final
# Obstacles from an image mask: the heart's dark surround becomes boxes, the swarm starts in the heart.
heart="$(cd "$(dirname "$0")/../.." && pwd)/scenarios/targets/heart.png"
"$bin/transport" "${short[@]}" --robots 200 --obstacle-file "image:$heart" --target "image:$heart" --out "$out/mask"
check mask "$out/mask" stuck_final

"$bin/crowding" "${short[@]}" --robots 300 --out "$out/crowding" 2> "$out/crowding.err" || fail "crowding exit"
check crowding-uncapped "$out/crowding/uncapped" l2_error_final_vs_capped_target
check crowding-capped "$out/crowding/capped" l2_error_final_vs_uncapped_target
[[ $(wc -l < "$out/crowding/compare.csv") -eq 3 ]] || fail "crowding: compare.csv rows"
grep -q '| capped |' "$out/crowding/compare.md" || fail "crowding: compare.md"
"$bin/crowding" --duration 0.2 --robots 1024 --out "$out/crowding-warn" 2> "$out/warn.err"
grep -q 'infeasible target' "$out/warn.err" || fail "crowding: no infeasibility warning"

"$bin/mixed" "${short[@]}" --robots 200 --out "$out/mixed"
check mixed "$out/mixed" robots_b
"$bin/failures" "${short[@]}" --robots 200 --fail-time 0.2 --out "$out/failures"
check failures "$out/failures" failure recovery_time_s l2_error_peak_after
"$bin/relay" "${short[@]}" --robots 200 --targets 'two-blobs@0,ring@0.2' --out "$out/relay"
check relay "$out/relay" target_index_final
"$bin/relay" "${short[@]}" --robots 200 --targets 'two-blobs@0,ring@0.2' --targets-interpolate --out "$out/smooth"
check relay-interpolated "$out/smooth" target_index_final
grep -Eq '"targets-interpolate": *true' "$out/smooth/summary.json" || fail "relay: targets-interpolate not in the summary"
"$bin/relay" "${short[@]}" --robots 200 --target-schedule moving-blob --moving-blob-period 2 --out "$out/blob" \
  2> "$out/blob.err"
check blob "$out/blob"
grep -Eq '"target_schedule": *"moving-blob"' "$out/blob/summary.json" || fail "relay: the moving blob is not the schedule"
# Issue 25, case 22: relay's own default targets are not the user's: choosing the moving blob says
# nothing about them, and the blob's period under relay's schedule names the schedule to choose.
grep -q "targets" "$out/blob.err" && fail "relay --target-schedule moving-blob warned about relay's targets: $(cat "$out/blob.err")"
"$bin/relay" "${short[@]}" --robots 200 --moving-blob-period 2 --out "$out/blob-unused" 2> "$out/blob-unused.err"
grep -q "add --target-schedule moving-blob to use it" "$out/blob-unused.err" ||
  fail "relay --moving-blob-period: no warning naming the schedule: $(cat "$out/blob-unused.err")"
grep -qi "both" "$out/blob-unused.err" && fail "relay --moving-blob-period: $(cat "$out/blob-unused.err")"
# A schedule's parameter without its schedule does nothing: a warning names the schedule to choose.
"$bin/transport" "${short[@]}" --robots 200 --moving-blob-period 2 --out "$out/unused" 2> "$out/unused.err"
grep -q "moving-blob-period = 2.0 is a parameter of target schedule 'moving-blob'" "$out/unused.err" ||
  fail "transport --moving-blob-period: no warning: $(cat "$out/unused.err")"
"$bin/spell" "${short[@]}" --robots 500 --out "$out/spell"
check spell "$out/spell"
"$bin/large" --duration 0.3 --quiet --robots 5000 --physics ideal --out "$out/large"
check large "$out/large"
# The 10,000-robot preset with its default Box2D in strips (physics-regions = auto: one per 2,500 robots).
"$bin/large10k" --duration 0.3 --quiet --out "$out/large10k"
# The 100,000-robot preset's own settings (substeps, strips) with 5,000 robots, for 0.2 s: auto gives
# two strips on any machine.
"$bin/large" --duration 0.2 --quiet --robots 5000 --out "$out/large_box2d"
check large "$out/large_box2d" physics_regions
check large10k "$out/large10k" physics_regions

# Bad relay specs stop before the run with exit code 2 and a clear message.
set +e
"$bin/relay" --targets 'ring@5' --quiet --out "$out/bad" 2> "$out/bad.err"; rc=$?
set -e
[[ $rc -eq 2 ]] || fail "relay: bad targets exit $rc"
grep -q 'first target must start at 0' "$out/bad.err" || fail "relay: message: $(cat "$out/bad.err")"
bad() {  # bad SUBSTRING EXECUTABLE ARGS...: exit code 2 and the message
  local text="$1" exe="$2"; shift 2
  set +e
  local got; got=$("$bin/$exe" --quiet --out "$out/bad" "$@" 2>&1); local rc=$?
  set -e
  [[ $rc -eq 2 && "$got" == *"$text"* ]] || fail "$exe $* -> exit $rc (want 2): $got"
}
bad "targets = '': empty" relay --targets ''
bad "unknown target schedule; allowed: static, relay or moving-blob" transport --target-schedule orbit
bad "targets = 'ring@0': one target, nothing to interpolate between" relay --targets 'ring@0' --targets-interpolate
bad "obstacle mask 'image:$out/absent.png': file '$out/absent.png' not found" transport --obstacle-file "image:$out/absent.png"
bad "is a PNG image, not a TOML obstacle list; for an obstacle mask write image:$heart" transport --obstacle-file "$heart"
# engine_demo reads its options like the scenarios (issue 17): named errors with exit 2, --help.
demo() {  # demo CODE SUBSTRING ARGS...
  local code="$1" text="$2"; shift 2
  set +e
  local got; got=$("$bin/engine_demo" "$@" 2>&1); local rc=$?
  set -e
  [[ $rc -eq $code && "$got" == *"$text"* ]] || fail "engine_demo $* -> exit $rc (want $code): $got"
}
demo 2 "GiB" --robots 2000000000
demo 2 "--robots = '1e3': not an integer" --robots 1e3
demo 2 "--seconds = 'abc': not a number" --seconds abc
demo 2 "unknown option '--robot'" --robot 5
demo 0 "usage: engine_demo" --help
demo 0 "mean Box2D step" --robots 50 --seconds 1
echo "suite_cli: all scenarios ran"
