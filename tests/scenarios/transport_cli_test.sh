#!/usr/bin/env bash
# The transport executable as a user meets it: each bad input gives a message naming the problem
# and exit code 2, never a crash; SIGINT mid-run flushes the outputs and exits 130.
set -u
exe=$(realpath "$1")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0

wrap=()  # a command the executable runs under (the read-only mount below)
expect() {  # expect CODE SUBSTRING ARGS...
  local code="$1" text="$2"; shift 2
  local out rc
  out=$(cd "$work" && "${wrap[@]}" "$exe" --quiet --duration 0.1 --robots 64 "$@" 2>&1); rc=$?
  if [[ $rc -ne $code || "$out" != *"$text"* ]]; then
    echo "FAIL: $* -> exit $rc (want $code), output: $out (want '$text')"
    failures=$((failures + 1))
  else
    echo "ok: $* -> $rc: ${out%%$'\n'*}"
  fi
}

expect 2 "did you mean 'alpha'" --alpah 0.1
expect 2 "alpha = '-1'" --alpha -1
expect 2 "sigma = 'nan'" --sigma nan
expect 2 "bandwidth = 'inf'" --bandwidth inf
expect 2 "robots = '0'" --robots 0
expect 2 "robots = '-3'" --robots -3
expect 2 "dt = '0'" --dt 0
expect 2 "substeps = '0'" --substeps 0
expect 2 "box2d, ideal, diff-drive or double-integrator" --physics bullet
expect 2 "dd-track" --plant diff-drive --dd-track 0
expect 2 "wheels must sit inside the robot" --plant diff-drive --dd-track 0.02
expect 2 "(di-gain + di-damping) * substep" --plant double-integrator --di-gain 300
expect 2 "radius" --radius 0.7
expect 2 "GiB" --robots 2000000000
expect 2 "cannot be opened" --config "$work/absent.toml"
expect 2 "unknown target 'nosuchshape'" --target nosuchshape
expect 2 "image" --target "image:$work/absent.png"
expect 0 "smaller than one grid cell" --bandwidth 0.005 --out "$work/warn"
printf 'robots = 10\nalpah = 3\n' > "$work/bad.toml"
expect 2 "did you mean 'alpha'" --config "$work/bad.toml"
# Unwritable output places. Permission bits do not stop root (CI runs as root), so: a path under a
# regular file, which no user can create; and a read-only directory, made read-only by a read-only
# bind mount in a private mount namespace when root (the mount is gone when the command ends), by
# its mode otherwise.
touch "$work/afile"
expect 2 "cannot create output directory '$work/afile/x': Not a directory" --out "$work/afile/x"
mkdir "$work/ro"
readonly_dir=yes
if [[ $(id -u) -ne 0 ]]; then
  chmod 555 "$work/ro"
elif unshare --mount sh -c 'mount --bind -o ro "$0" "$0" && ! touch "$0/probe" 2>/dev/null' "$work/ro"; then
  wrap=(unshare --mount sh -c 'mount --bind -o ro "$0" "$0" && exec "$@"' "$work/ro")
else
  echo "FAIL: running as root and cannot make a read-only mount (unshare --mount): the read-only check cannot run"
  failures=$((failures + 1))
  readonly_dir=no
fi
if [[ $readonly_dir == yes ]]; then
  expect 2 "cannot create output directory '$work/ro/x'" --out "$work/ro/x"
  expect 2 "output directory '$work/ro' is not writable" --out "$work/ro"
fi
wrap=()
expect 2 "cannot create output directory" --out "/proc/swarm_no_such_dir"
PATH=/nonexistent expect 2 "ffmpeg" --video --out "$work/video"

# Issue 17: requests a run cannot honour are refused, never quietly substituted.
expect 2 "control periods, more than the" --duration 1e19
expect 2 "frames are taken once per control period" --frames --fps 1000 --out "$work/fps"
expect 2 "shorter than the control period" --sample-interval 1e-9
expect 2 "after the end of the run" --figure-times 0,50
expect 2 "it must lie in [0.00390625, 0.25] m" --bandwidth 1e7
expect 2 "less than a quarter of a grid cell" --bandwidth 1e-9
expect 2 "less than a quarter of a grid cell" --arena-width 100 --arena-height 100
expect 2 "seed = '99999999999999999999': out of range" --seed 99999999999999999999
expect 2 "alpha = '1e400' m^2/s: out of range" --alpha 1e400
expect 2 "unknown initial 'nosuch'" --initial nosuch
expect 2 "initial 'image:" --initial "image:$work/absent.png"
expect 2 "not a regular file" --target image:/dev/zero
# Actuator noise beyond Box2D's per-step clamp: split into Box2D steps (warned), refused past 1000.
expect 0 "Box2D steps (that many times the physics cost)" --radius 0.0003 --sigma 0.002 --duration 0.04 --out "$work/tiny"
expect 2 "Box2D would need" --radius 0.00002 --sigma 1 --out "$work/tinier"
expect 2 "Box2D plants allow at most 65536" --radius 0.00001 --out "$work/tiniest"
truncate -s 300M "$work/huge.png"
expect 2 "larger than the 268435456 bytes allowed" --target "image:$work/huge.png"
truncate -s 200M "$work/big.png"
# Refused from its header: a 200 MB file that is no image costs no memory (the whole file was read first).
rss=$(cd "$work" && python3 -c 'import resource, subprocess, sys
subprocess.run(sys.argv[1:], stderr=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss // 1024)' "$exe" --quiet --target "image:$work/big.png")
if (( rss > 100 )); then echo "FAIL: a 200 MB non-image cost $rss MB"; failures=$((failures + 1)); else echo "ok: a 200 MB non-image refused at $rss MB peak"; fi
rm -f "$work/huge.png" "$work/big.png"
ln -s /nonexistent/swarm_target "$work/dangling"
expect 2 "is a symbolic link to '/nonexistent/swarm_target', which does not exist" --out "$work/dangling"
printf 'start = 2024-01-01\n' > "$work/date.toml"
expect 2 "unknown parameter 'start'" --config "$work/date.toml"
printf 'duration = 2024-01-01\n' > "$work/date.toml"
expect 2 "key 'duration': is a TOML date or time" --config "$work/date.toml"
printf '[fixed]\nrobots = 3\n' > "$work/table.toml"
expect 2 "unknown parameter 'fixed'" --config "$work/table.toml"
printf 'robots = { n = 3 }\n' > "$work/table.toml"
expect 2 "key 'robots': is a table" --config "$work/table.toml"
: > "$work/empty.toml"
expect 2 "is empty" --config "$work/empty.toml"
expect 2 "is a directory" --config "$work"
printf 'max_speed = 0.3\nmax-speed = 0.4\n' > "$work/both.toml"
expect 2 "are the same parameter 'max-speed'" --config "$work/both.toml"
# Output errors are errors: --help and --print-config to a full disk or a closed stdout.
for what in --help --print-config; do
  "$exe" $what > /dev/full 2> /dev/null; rc=$?
  [[ $rc -eq 1 ]] && echo "ok: $what > /dev/full -> 1" || { echo "FAIL: $what > /dev/full -> $rc"; failures=$((failures + 1)); }
  "$exe" $what >&- 2> /dev/null; rc=$?
  [[ $rc -eq 1 ]] && echo "ok: $what with stdout closed -> 1" || { echo "FAIL: $what >&- -> $rc"; failures=$((failures + 1)); }
done

# SIGINT mid-run: current period finishes, outputs flushed, summary says interrupted, exit 130.
(cd "$work" && exec "$exe" --quiet --duration 600 --robots 256 --out "$work/int") &
pid=$!
sleep 3
kill -INT $pid
wait $pid; rc=$?
rows=$(($(wc -l < "$work/int/metrics.csv") - 1))
if [[ $rc -ne 130 ]] || ! grep -q '"interrupted": true' "$work/int/summary.json" || [[ $rows -lt 2 ]]; then
  echo "FAIL: SIGINT -> exit $rc, $rows metric rows"; failures=$((failures + 1))
else
  echo "ok: SIGINT -> 130 with $rows metric rows and interrupted summary"
fi

echo "transport_cli: $failures failed"
exit $((failures > 0))
