#!/usr/bin/env bash
# The reliability principles of docs/reliability.md, tested as a hostile user would:
#  1. one run per output directory: reruns into a used directory killed with SIGKILL at random
#     points, a numerical fault and a full disk leave the complete old run (moved to stale-*/) and a
#     new run marked unfinished, never a mix;
#  2. one writer per output directory: a second run into a directory in use is refused (exit 2,
#     naming the directory and the pid), and the lock dies with its holder;
#  3. interrupts work in every phase: placement, target building, a long KDE, a stalled ffmpeg, the
#     loop; SIGHUP like SIGTERM; each run stops within about a second and records how it ended.
# Usage: reliability_test.sh BIN_DIR
set -u
bin=$(realpath "$1")
exe="$bin/transport"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
ok() { echo "ok: $*"; }

# state DIR: the state in DIR/run.json ("" if absent or unreadable).
state() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["state"])' "$1/run.json" 2>/dev/null; }

# wait_for FILE [SECONDS]: until FILE exists.
wait_for() {
  for _ in $(seq $((${2:-30} * 10))); do [[ -e "$1" ]] && return 0; sleep 0.1; done
  return 1
}

# stop_within PID SIGNAL LIMIT_S: sends SIGNAL, waits; sets rc and elapsed (s); fails if slower.
stop_within() {
  local pid=$1 sig=$2 limit=$3 start=$EPOCHREALTIME
  kill -"$sig" "$pid"
  wait "$pid"; rc=$?
  elapsed=$(awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.2f", b - a }')
  if awk -v e="$elapsed" -v l="$limit" 'BEGIN { exit !(e > l) }'; then fail "SIG$sig took ${elapsed}s to stop the run (limit ${limit}s)"; fi
}

# ---- 1. One run per output directory ---------------------------------------------------------
old=(--quiet --robots 100 --duration 1 --frames --fps 10 --size 64x48 --seed 3)
"$exe" "${old[@]}" --out "$work/p1"; rc=$?
[[ $rc -eq 0 && $(state "$work/p1") == complete ]] && ok "the first run is complete" || fail "first run rc=$rc"

# The directory must hold either the complete first run, or a new run marked unfinished beside
# nothing of another run; every stale-*/ holds exactly one run; the first run survives intact.
check_p1() {
  python3 - "$work/p1" "$1" <<'PY' || fail "after $1: the directory is not one consistent run"
import json, os, struct, sys, glob
d, when = sys.argv[1], sys.argv[2]
outputs = ["summary.json", "metrics.csv", "trajectory.csv", "fields", "frames", "video.mp4", "error.png", "figure.png"]
def size(png):
    with open(png, "rb") as f:
        head = f.read(24)
    return struct.unpack(">II", head[16:24]) if len(head) == 24 else None
def one_run(path, allow_incomplete):
    manifest = os.path.join(path, "run.json")
    if not os.path.exists(manifest):
        # killed while moving the earlier run aside: no manifest, so not a finished run, and no summary
        assert not os.path.exists(os.path.join(path, "summary.json")), f"{path}: summary without run.json"
        return None
    m = json.load(open(manifest))
    frames = glob.glob(os.path.join(path, "frames", "*.png"))
    sizes = {size(f) for f in frames} - {None}
    assert len(sizes) <= 1, f"{path}: frames of two runs {sizes}"
    if m["state"] == "complete":
        s = json.load(open(os.path.join(path, "summary.json")))
        assert s["parameters"]["robots"] == 100 and s["interrupted"] is False, f"{path}: complete but not the first run"
        rows = open(os.path.join(path, "metrics.csv")).read().count("\n") - 1
        assert rows == 11 and len(frames) == 11 and sizes == {(64, 48)}, f"{path}: first run not intact ({rows} rows)"
        return "complete"
    assert allow_incomplete and m["state"] == "running", f"{path}: state {m['state']}"
    assert not os.path.exists(os.path.join(path, "summary.json")), f"{path}: a killed run with a summary"
    assert sizes <= {(96, 64)}, f"{path}: old frames beside the new run"
    started = m["started_utc"]
    import calendar, time
    t0 = calendar.timegm(time.strptime(started, "%Y-%m-%dT%H:%M:%SZ"))
    for name in outputs:
        p = os.path.join(path, name)
        if os.path.exists(p):
            assert os.path.getmtime(p) >= t0 - 1, f"{path}/{name} is older than the run beside it"
    return "running"
top = one_run(d, True)
stale = sorted(glob.glob(os.path.join(d, "stale-*")))
states = [one_run(s, True) for s in stale]
assert (top == "complete") + states.count("complete") == 1, f"the first run is not exactly once intact: {top} {states}"
print(f"ok: after {when}: top-level run {top}, stale runs {states}")
PY
}

new=(--quiet --robots 400 --duration 60 --frames --fps 10 --size 96x64 --trajectory)
for k in 1 2 3 4 5; do
  "$exe" "${new[@]}" --seed $k --out "$work/p1" 2> /dev/null &
  pid=$!
  sleep "$(python3 -c "import random; print(round(random.uniform(0, 1.5), 2))")"
  kill -KILL $pid; wait $pid 2> /dev/null
  check_p1 "SIGKILL $k of a rerun"
done

# A runtime failure and a full disk: the new run is marked failed, the old one kept aside. (No input
# makes a numerical fault any more: values that would overflow are refused; the failure here is an
# "ffmpeg" that reads every frame, exits 0 and writes no file, which is not a complete video: issue 25.)
mkdir -p "$work/null-bin"
printf '#!/bin/sh\ncat > /dev/null\nexit 0\n' > "$work/null-bin/ffmpeg"
chmod +x "$work/null-bin/ffmpeg"
PATH="$work/null-bin:$PATH" "$exe" --quiet --physics ideal --robots 64 --duration 0.2 --video --size 64x48 --fps 25 \
  --out "$work/p1" 2> "$work/fault.txt"; rc=$?
[[ $rc -eq 1 && $(state "$work/p1") == failed && ! -e "$work/p1/summary.json" ]] && grep -q "wrote\|left no file" "$work/fault.txt" \
  && ok "ffmpeg without a file: exit 1, run.json failed, no summary" || fail "ffmpeg without a file rc=$rc state $(state "$work/p1"): $(cat "$work/fault.txt")"
(ulimit -f 64; trap '' XFSZ; exec "$exe" --quiet --robots 400 --duration 5 --trajectory --out "$work/p1") 2> "$work/full.txt"; rc=$?
[[ $rc -eq 1 && $(state "$work/p1") == failed && ! -e "$work/p1/summary.json" ]] && grep -q "trajectory.csv" "$work/p1/run.json" \
  && ok "disk full: exit 1, run.json failed naming trajectory.csv" || fail "disk full rc=$rc: $(cat "$work/full.txt")"
python3 - "$work/p1" <<'PY' || fail "the first run is not intact in stale-*/"
import glob, json, sys
found = [s for s in glob.glob(sys.argv[1] + "/stale-*") if json.load(open(s + "/run.json"))["state"] == "complete"]
assert len(found) == 1, found
print(f"ok: the first run is intact in {found[0].rsplit('/', 1)[1]}")
PY

# ---- 2. One writer per output directory --------------------------------------------------------
"$exe" --quiet --robots 1000 --duration 60 --out "$work/p2" &
first=$!
wait_for "$work/p2/metrics.csv" || fail "the first writer did not start"
err=$("$exe" --quiet --duration 1 --robots 200 --physics ideal --out "$work/p2" 2>&1); rc=$?
[[ $rc -eq 2 && "$err" == *"output directory '$work/p2' is in use by another run (pid $first holds"* ]] \
  && ok "second writer refused: $err" || fail "second writer rc=$rc: $err"
sleep 1
python3 - "$work/p2/metrics.csv" <<'PY' || fail "the first writer's metrics.csv is corrupt"
data = open(__import__("sys").argv[1], "rb").read()
assert b"\0" not in data, "NUL bytes"
header, *lines = data.decode().split("\n")[:-1]
assert all(len(l.split(",")) == len(header.split(",")) for l in lines), "foreign rows"
print(f"ok: the first writer's metrics.csv is its own ({len(lines)} rows, no NUL)")
PY
kill -KILL $first; wait $first 2> /dev/null
"$exe" --quiet --duration 0.2 --robots 64 --out "$work/p2"; rc=$?
[[ $rc -eq 0 && $(state "$work/p2") == complete ]] && ok "the lock died with its SIGKILLed holder" || fail "after SIGKILL rc=$rc"

# ---- 3. Interrupts in every phase --------------------------------------------------------------
# phase NAME LIMIT_S SIGNAL WANT_EXIT WANT_STATE DELAY_S ARGS...: starts a run, signals it after DELAY_S.
phase() {
  local name=$1 limit=$2 sig=$3 want=$4 want_state=$5 delay=$6; shift 6
  "$exe" --quiet --out "$work/$name" "$@" 2> "$work/$name.err" &
  local pid=$!
  sleep "$delay"
  stop_within $pid "$sig" "$limit"
  local s
  s=$(state "$work/$name")
  if [[ $rc -eq $want && "$s" == "$want_state" ]]; then ok "$name: SIG$sig -> exit $rc in ${elapsed}s, run.json $s"
  else fail "$name: SIG$sig -> exit $rc (want $want), run.json '$s' (want $want_state): $(tail -3 "$work/$name.err")"; fi
}
# Placement of 200,000 discs at half the packing fraction takes tens of seconds.
phase placement 2.5 INT 130 interrupted 2 --robots 200000 --radius 0.0009 --duration 1
grep -q "during robot placement" "$work/placement/run.json" || fail "placement: run.json does not name the phase"
# Building (sampling, then smoothing with a 0.3 m kernel) a 4096 x 4096 target takes minutes.
phase target 2.5 TERM 143 interrupted 2 --physics ideal --robots 64 --grid 4096 --target-smoothing 0.3 --duration 1
grep -Eq "during (building|smoothing) the target" "$work/target/run.json" || fail "target: run.json does not name the phase"
# A million point robots with a wide truncated kernel: seconds per estimate.
phase kde 2.5 INT 130 interrupted 2.5 --physics ideal --robots 1000000 --kde-method truncated --bandwidth 0.25 --duration 5
[[ ! -e "$work/kde/summary.json" ]] || python3 -c 'import json,sys; assert json.load(open(sys.argv[1]))["interrupted"]' "$work/kde/summary.json" \
  || fail "kde: summary does not say interrupted"
# SIGHUP is handled like SIGTERM: the period finishes, summary.json says interrupted.
phase hangup 2.5 HUP 129 interrupted 2 --robots 256 --duration 600
python3 -c 'import json,sys; assert json.load(open(sys.argv[1]))["interrupted"] is True' "$work/hangup/summary.json" \
  && ok "hangup: summary says interrupted" || fail "hangup: no interrupted summary"
# An ffmpeg that stops reading: the run does not wait for it.
mkdir -p "$work/stall-bin"
printf '#!/bin/sh\necho $$ > "%s/stall.pid"\nexec sleep 600\n' "$work" > "$work/stall-bin/ffmpeg"
chmod +x "$work/stall-bin/ffmpeg"
PATH="$work/stall-bin:$PATH" phase stalled-ffmpeg 3.5 INT 130 interrupted 3 --robots 64 --duration 600 --video --size 640x360 --fps 50
grep -q "given up" "$work/stalled-ffmpeg.err" && ok "stalled ffmpeg: warned" || fail "stalled ffmpeg: no warning: $(cat "$work/stalled-ffmpeg.err")"
stalled=$(cat "$work/stall.pid" 2> /dev/null)
if [[ -n "$stalled" ]] && kill -0 "$stalled" 2> /dev/null; then fail "the stalled ffmpeg (pid $stalled) was left running"; kill -KILL "$stalled"; fi

echo "reliability_test: $failures failed"
exit $((failures > 0))
