#!/usr/bin/env bash
# Interrupting transport mid-run, as a user (Ctrl-C, kill) or the system (OOM killer) does:
#  - SIGTERM: exit 143, metrics.csv holds every sample so far (floor(t / 0.1) + 1 rows for the
#    simulated_seconds t of summary.json), summary.json is valid JSON with "interrupted": true;
#  - SIGINT with --video --frames, to the process and to its whole process group (a terminal's
#    Ctrl-C): exit 130, video.mp4 playable with as many frames as frames/ holds (+-1);
#  - SIGKILL: no handler runs, yet summary.json is absent or valid (written atomically, never
#    truncated), metrics.csv parses line by line except possibly a partial last line, and the
#    fragmented video.mp4 stays playable.
set -u
exe=$(realpath "$1")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# start NAME ARGS...: runs transport in its own process group (so a group signal reaches only it and
# its ffmpeg), sets $pid, and waits until the run has written a few metric rows.
start() {
  local name="$1"; shift
  (cd "$work" && exec setsid "$exe" --quiet --duration 600 --robots 256 --out "$work/$name" "$@") &
  pid=$!
  for _ in $(seq 100); do
    [[ -f "$work/$name/metrics.csv" && $(wc -l < "$work/$name/metrics.csv") -ge 12 ]] && break
    sleep 0.2
  done
  sleep 1
}

# check_outputs DIR SIGNAL_NAME: metrics rows against summary.json.
check_outputs() {
  python3 - "$1" "$2" <<'PY' || fail "$2: outputs of $1"
import json, math, sys
d, name = sys.argv[1], sys.argv[2]
summary = json.load(open(f"{d}/summary.json"))  # raises on invalid JSON
lines = open(f"{d}/metrics.csv").read().splitlines()
rows = len(lines) - 1
t = summary["simulated_seconds"]
want = math.floor(t / 0.1 + 1e-6) + 1
assert summary["interrupted"] is True, "summary does not say interrupted"
assert rows == want, f"{rows} metric rows for t = {t} s, want {want}"
assert abs(float(lines[-1].split(",")[0]) - 0.1 * (rows - 1)) < 1e-6, "last row time"
print(f"ok: {name}: summary valid, interrupted, {rows} rows for t = {t:.2f} s")
PY
}

# frames_match DIR WHAT: ffprobe decodes as many frames as frames/ holds, +-1.
frames_match() {
  local decoded pngs
  decoded=$(ffprobe -v error -select_streams v:0 -count_frames -show_entries stream=nb_read_frames \
            -of csv=p=0 "$1/video.mp4" 2>&1)
  pngs=$(find "$1/frames" -name 'frame_*.png' | wc -l)
  if [[ ! "$decoded" =~ ^[0-9]+$ ]] || (( pngs < 2 || decoded < pngs - 1 || decoded > pngs + 1 )); then
    fail "$2: video decodes '$decoded' frames, frames/ holds $pngs"
  else
    echo "ok: $2: video.mp4 decodes $decoded frames, frames/ holds $pngs"
  fi
}

start term
kill -TERM $pid; wait $pid; rc=$?
[[ $rc -eq 143 ]] || fail "SIGTERM -> exit $rc, want 143"
check_outputs "$work/term" SIGTERM

if command -v ffprobe >/dev/null; then
  video=(--video --frames --fps 5 --size 320x180)
  start int "${video[@]}"
  kill -INT $pid; wait $pid; rc=$?
  [[ $rc -eq 130 ]] || fail "SIGINT -> exit $rc, want 130"
  check_outputs "$work/int" SIGINT
  frames_match "$work/int" SIGINT

  # A terminal's Ctrl-C reaches the whole process group; ffmpeg runs in its own group, so only
  # transport sees it and still finishes the video.
  start group "${video[@]}"
  kill -INT -- -$pid; wait $pid; rc=$?  # setsid made transport the group leader
  if [[ $rc -ne 130 ]]; then
    echo "FAIL: SIGINT to the process group (Ctrl-C) -> exit $rc, want 130"; failures=$((failures + 1))
  else
    check_outputs "$work/group" "SIGINT to the group"
    frames_match "$work/group" "SIGINT to the group"
  fi
else
  echo "skip: SIGINT video checks (no ffprobe)"
fi

kill_video=()
command -v ffprobe >/dev/null && kill_video=(--video --fps 5 --size 320x180)
start kill "${kill_video[@]}"
ffmpeg_pid=$(cat /proc/$pid/task/*/children 2>/dev/null | tr ' ' '\n' | grep . | head -n 1)
kill -KILL $pid; wait $pid; rc=$?
[[ $rc -eq 137 ]] || fail "SIGKILL -> exit $rc, want 137"
python3 - "$work/kill" <<'PY' || fail "SIGKILL: outputs"
import json, os, sys
d = sys.argv[1]
if os.path.exists(f"{d}/summary.json"):
    json.load(open(f"{d}/summary.json"))
lines = open(f"{d}/metrics.csv").read().split("\n")
assert lines[0].startswith("t,l2_error"), "header"
complete = lines[1:-1]  # the text after the last newline may be a partial row
for line in complete:
    fields = [float(x) for x in line.split(",")]
    assert len(fields) == len(lines[0].split(",")), f"row '{line}'"
print(f"ok: SIGKILL: summary {'valid' if os.path.exists(d + '/summary.json') else 'absent'}, "
      f"{len(complete)} complete metric rows, trailing partial line {lines[-1]!r}")
PY
if [[ ${#kill_video[@]} -gt 0 ]]; then
  # The orphaned ffmpeg sees end of input and finishes the file; wait for it before probing.
  while [[ -n "$ffmpeg_pid" ]] && kill -0 "$ffmpeg_pid" 2>/dev/null; do sleep 0.1; done
  decoded=$(ffprobe -v error -select_streams v:0 -count_frames -show_entries stream=nb_read_frames \
            -of csv=p=0 "$work/kill/video.mp4" 2>&1)
  if [[ "$decoded" =~ ^[0-9]+$ ]] && (( decoded >= 1 )); then echo "ok: SIGKILL: video.mp4 decodes $decoded frames"
  else fail "SIGKILL: video.mp4 not playable: $decoded"; fi
fi

echo "interrupt_test: $failures failed"
exit $((failures > 0))
