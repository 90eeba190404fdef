#!/usr/bin/env bash
# sweep and robustness end to end on tiny runs (64 robots, 0.4 s): every combination runs once,
# a restart runs nothing, a deleted run is rerun, failures are reported, the MPI path (if built and
# mpirun exists) gives the same table, and robustness' report agrees with its runs' own summaries.
# Usage: sweep_cli_test.sh BIN_DIR (holding sweep, robustness, transport)
set -u
bin=$(realpath "$1")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
ok() { echo "ok: $*"; }

cat > "$work/grid.toml" <<'TOML'
scenario = "transport"
seeds = [1, 2]
[fixed]
duration = 0.4
robots = 64
[grid]
alpha = [0.02, 0.04]
TOML

# 1. Four runs, in their own directories.
err=$("$bin/sweep" "$work/grid.toml" --out "$work/s" 2>&1); rc=$?
[[ $rc -eq 0 && "$err" == *"4 runs: 4 ran, 0 already done, 0 failed"* ]] && ok "first sweep: $err" || fail "first sweep rc=$rc: $err"
for run in alpha=0.02_seed=1 alpha=0.02_seed=2 alpha=0.04_seed=1 alpha=0.04_seed=2; do
  [[ -s "$work/s/runs/$run/summary.json" && -f "$work/s/runs/$run/log.txt" ]] || fail "no summary/log in runs/$run"
done
# 2. A restart runs nothing.
err=$("$bin/sweep" "$work/grid.toml" --out "$work/s" 2>&1); rc=$?
[[ $rc -eq 0 && "$err" == *"0 ran, 4 already done"* ]] && ok "restart: $err" || fail "restart rc=$rc: $err"
# 3. A deleted run is rerun, and only that one; so is one whose summary says interrupted.
rm -rf "$work/s/runs/alpha=0.04_seed=1"
sed -i 's/"interrupted": false/"interrupted": true/' "$work/s/runs/alpha=0.02_seed=2/summary.json"
err=$("$bin/sweep" "$work/grid.toml" --out "$work/s" 2>&1); rc=$?
[[ $rc -eq 0 && "$err" == *"2 ran, 2 already done"* ]] && ok "rerun of a deleted and an interrupted run: $err" || fail "rerun rc=$rc: $err"
[[ -s "$work/s/runs/alpha=0.04_seed=1/summary.json" ]] || fail "deleted run not rerun"
# 4. sweep.csv: header and 4 ok rows.
csv="$work/s/sweep.csv"
header="name,alpha,seed,status,exit_code,l2_error_initial,l2_error_final,plateau,time_to_2x_plateau,wall_seconds,realtime_factor,mean_contacts,max_overlap,mean_limited_fraction"
[[ "$(head -1 "$csv")" == "$header" ]] && ok "sweep.csv header" || fail "sweep.csv header: $(head -1 "$csv")"
rows=$(tail -n +2 "$csv" | awk -F, '$4 == "ok" && $7 != "" && NF == 14' | wc -l)
[[ $rows -eq 4 && $(wc -l < "$csv") -eq 5 ]] && ok "sweep.csv has 4 ok rows" || fail "sweep.csv: $(cat "$csv")"
# l2_error_final in the table is the run's own.
want=$(grep -o '"l2_error_final": [^,]*' "$work/s/runs/alpha=0.04_seed=2/summary.json" | awk '{print $2 + 0}')
got=$(awk -F, '$1 == "alpha=0.04_seed=2" {print $7 + 0}' "$csv")
[[ -n "$want" && "$want" == "$got" ]] && ok "sweep.csv l2_error_final = summary's ($got)" || fail "l2_error_final $got != $want"

# 5. Bad input: exit 2 naming file and key, nothing run.
printf 'scenario = "transport"\n[grid]\nalpah = [1]\n' > "$work/bad.toml"
err=$("$bin/sweep" "$work/bad.toml" --out "$work/bad" 2>&1); rc=$?
[[ $rc -eq 2 && "$err" == *"bad.toml"*"'alpah' (did you mean 'alpha'?)"* && ! -e "$work/bad" ]] && ok "bad key: $err" || fail "bad key rc=$rc: $err"
printf 'scenario = "nosuch"\n[grid]\nalpha = [1]\n' > "$work/bad2.toml"
err=$("$bin/sweep" "$work/bad2.toml" --out "$work/bad" 2>&1); rc=$?
[[ $rc -eq 2 && "$err" == *"'scenario'"*"nosuch"* ]] && ok "unknown scenario: $err" || fail "unknown scenario rc=$rc: $err"
# A program that is not a scenario (sweep itself) is named so, not as a failed --list-parameters.
printf 'scenario = "sweep"\n[grid]\nalpha = [1]\n' > "$work/bad3.toml"
err=$("$bin/sweep" "$work/bad3.toml" --out "$work/bad" 2>&1); rc=$?
[[ $rc -eq 2 && "$err" == *"is not a scenario program"* ]] && ok "not a scenario: $err" || fail "not a scenario rc=$rc: $err"
err=$("$bin/robustness" --scenario engine_demo --out "$work/bad" 2>&1); rc=$?
[[ $rc -eq 2 && "$err" == *"scenario 'engine_demo'"*"is not a scenario program"* ]] && ok "robustness, not a scenario: $err" ||
  fail "robustness --scenario engine_demo rc=$rc: $err"
# A path to a program of one's own: the grid names it relative to the grid file.
printf 'scenario = "bin/transport"\n[fixed]\nduration = 0.2\nrobots = 64\n[grid]\nalpha = [0.03]\n' > "$work/path.toml"
mkdir -p "$work/bin" && cp "$bin/transport" "$work/bin/transport"
err=$("$bin/sweep" "$work/path.toml" --out "$work/path" 2>&1); rc=$?
[[ $rc -eq 0 && "$err" == *"1 runs: 1 ran"* ]] && ok "a scenario by its path: $err" || fail "scenario by path rc=$rc: $err"
printf 'scenario = "bin/absent"\n[grid]\nalpha = [1]\n' > "$work/bad4.toml"
err=$("$bin/sweep" "$work/bad4.toml" --out "$work/bad" 2>&1); rc=$?
[[ $rc -eq 2 && "$err" == *"bin/absent is not an executable file"* ]] && ok "a missing path: $err" || fail "missing path rc=$rc: $err"
# robustness and distributed: a name listed twice is refused (it counted every run twice).
err=$("$bin/robustness" --controllers feedback,feedback --out "$work/bad" 2>&1); rc=$?
[[ $rc -eq 2 && "$err" == *"'feedback' is listed twice"* ]] && ok "robustness duplicate: $err" || fail "robustness duplicate rc=$rc: $err"
err=$("$bin/distributed" --radii 0.1,0.1 --out "$work/bad" 2>&1); rc=$?
[[ $rc -eq 2 && "$err" == *"is listed twice"* ]] && ok "distributed duplicate: $err" || fail "distributed duplicate rc=$rc: $err"

# 6. A failing run (a failure at run time: an "ffmpeg" that writes no video) is reported with its log
#    and does not stop the others; exit 1.
mkdir -p "$work/null-bin"
printf '#!/bin/sh\ncat > /dev/null\nexit 0\n' > "$work/null-bin/ffmpeg"
chmod +x "$work/null-bin/ffmpeg"
cat > "$work/fail.toml" <<TOML
scenario = "transport"
[fixed]
duration = 0.2
robots = 64
physics = "ideal"
size = "64x48"
fps = 25
[grid]
video = [false, true]
TOML
err=$(PATH="$work/null-bin:$PATH" "$bin/sweep" "$work/fail.toml" --out "$work/f" 2>&1); rc=$?
[[ $rc -eq 1 && "$err" == *"failed; see $work/f/runs/"*"/log.txt"* && "$err" == *"1 failed"* ]] && ok "failure reported" || fail "failure rc=$rc: $err"
[[ $(grep -c ',ok,' "$work/f/sweep.csv") -eq 1 && $(grep -c ',failed,1,' "$work/f/sweep.csv") -eq 1 ]] || fail "fail sweep.csv: $(cat "$work/f/sweep.csv")"

# 6b. Issue 17: every combination is checked as a run checks itself, target specs and image files
#     included, before anything starts: exit 2, nothing run.
for target in '"a/b"' "\"image:$work/absent.png\""; do
  printf 'scenario = "transport"\n[fixed]\nduration = 0.2\n[grid]\ntarget = ["two-blobs", %s]\n' "$target" > "$work/spec.toml"
  rm -rf "$work/spec"
  err=$("$bin/sweep" "$work/spec.toml" --out "$work/spec" 2>&1); rc=$?
  [[ $rc -eq 2 && "$err" == *"is rejected by transport"*"target"* && ! -e "$work/spec/runs" ]] \
    && ok "bad target $target refused before the start: ${err:0:140}" || fail "bad target $target rc=$rc: $err"
done

# 6c. 10,000 combinations are checked in seconds, in-process (no child per combination).
python3 - "$work/big.toml" <<'PY'
import sys
alphas = ", ".join(f"{0.01 + 0.0004 * k:.4f}" for k in range(100))
bandwidths = ", ".join(f"{0.02 + 0.0004 * k:.4f}" for k in range(100))
open(sys.argv[1], "w").write(f'scenario = "transport"\n[grid]\nalpha = [{alphas}]\nbandwidth = [{bandwidths}]\n')
PY
start=$EPOCHREALTIME
err=$("$bin/sweep" "$work/big.toml" --out "$work/big" --dry-run 2>&1 > /dev/null); rc=$?
seconds=$(awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }')
[[ $rc -eq 0 && "$err" == *"10000 runs (0 already done)"* ]] && awk -v s="$seconds" 'BEGIN { exit !(s < 30) }' \
  && ok "10,000-combination dry run in ${seconds}s" || fail "10,000-combination dry run rc=$rc in ${seconds}s: $err"

# 6d. A SIGKILLed sweep leaves no run behind: each child stops as an interrupted run.
printf 'scenario = "transport"\n[fixed]\nduration = 600\nrobots = 64\n[grid]\nalpha = [0.02, 0.04]\n' > "$work/long.toml"
"$bin/sweep" "$work/long.toml" --out "$work/k" --jobs 2 2> /dev/null &
sweep_pid=$!
for _ in $(seq 100); do
  [[ -f "$work/k/runs/alpha=0.02_seed=1/metrics.csv" && -f "$work/k/runs/alpha=0.04_seed=1/metrics.csv" ]] && break
  sleep 0.1
done
kill -KILL $sweep_pid; wait $sweep_pid 2> /dev/null
sleep 3
left=$(for p in /proc/[0-9]*; do tr '\0' ' ' < "$p/cmdline" 2> /dev/null | grep -q -- "--out $work/k/runs" && echo "${p#/proc/}"; done)
states=$(for r in "$work"/k/runs/*/; do python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["state"])' "$r/run.json"; done | tr '\n' ' ')
[[ -z "$left" && "$states" == "interrupted interrupted " ]] && ok "SIGKILLed sweep: children stopped, runs say $states" \
  || { fail "SIGKILLed sweep left '$left' running, run states '$states'"; for p in $left; do kill -KILL "$p"; done; }

# 6e. A sweep that fails on an I/O error while a run goes on stops that run before it exits.
rm -rf "$work/io"
mkdir -p "$work/io/runs/alpha=0.04_seed=1/command.txt/occupied"  # command.txt cannot be written
err=$("$bin/sweep" "$work/long.toml" --out "$work/io" --jobs 2 2>&1); rc=$?
left=$(for p in /proc/[0-9]*; do tr '\0' ' ' < "$p/cmdline" 2> /dev/null | grep -q -- "--out $work/io/runs" && echo "${p#/proc/}"; done)
[[ $rc -eq 1 && -z "$left" && "$err" == *"command.txt"* ]] && ok "I/O failure: sweep exit 1 with no run left: ${err:0:120}" \
  || { fail "I/O failure rc=$rc, left '$left': $err"; for p in $left; do kill -KILL "$p"; done; }

# 7. MPI: the same grid over 2 ranks gives the same deterministic columns.
if command -v mpirun > /dev/null && ldd "$bin/sweep" | grep -q libmpi; then
  err=$(mpirun --allow-run-as-root --oversubscribe -np 2 "$bin/sweep" "$work/grid.toml" --out "$work/m" 2>&1); rc=$?
  cut -d, -f1-7 "$csv" > "$work/local.cols"
  cut -d, -f1-7 "$work/m/sweep.csv" > "$work/mpi.cols" 2> /dev/null
  if [[ $rc -eq 0 ]] && cmp -s "$work/local.cols" "$work/mpi.cols"; then ok "MPI sweep.csv matches the local one"
  else fail "MPI rc=$rc: $err"; diff "$work/local.cols" "$work/mpi.cols"; fi
else
  echo "skip: MPI path (no mpirun or sweep built without MPI)"
fi

# 8. robustness: 7 settings (ideal, 3 radii, each radius again on the capped target) x 2 seeds; the
#    report's numbers are the runs' own.
err=$("$bin/robustness" --seeds 2 --duration 0.4 --set robots=64 --out "$work/r" 2>&1); rc=$?
[[ $rc -eq 0 && "$err" == *"14 runs: 14 ran"* ]] && ok "robustness: $err" || fail "robustness rc=$rc: $err"
rep="$work/r/report.csv"
[[ "$(head -1 "$rep")" == "setting,physics,radius_m,area_fraction,sigma,target,required_area_fraction,feasible,seeds_ok,seeds,final_l2_mean,final_l2_std,time_to_2x_plateau_mean,time_to_2x_plateau_std,plateau_mean,plateau_std,mean_contacts_mean,mean_contacts_std,max_overlap_mean,max_overlap_std,max_overlap_over_radius_mean,max_overlap_over_radius_std,mean_limited_fraction_mean,mean_limited_fraction_std,mean_heading_error_mean,mean_heading_error_std" ]] \
  && ok "report.csv header" || fail "report.csv header: $(head -1 "$rep")"
settings=$(tail -n +2 "$rep" | cut -d, -f1 | tr '\n' ' ')
[[ "$settings" == "ideal box2d_r=0.02 box2d_r=0.02_capped box2d_r=0.04 box2d_r=0.04_capped box2d_r=0.048 box2d_r=0.048_capped " ]] \
  && ok "settings: $settings" || fail "settings: $settings"
# area fraction N pi r^2 / A for r = 0.02 at N = 64: 0.0804
awk -F, '$1 == "box2d_r=0.02" { exit !($4 > 0.0803 && $4 < 0.0806 && $9 == 2) }' "$rep" || fail "area fraction / seeds_ok: $(grep box2d_r=0.02, "$rep")"
for setting in "ideal:physics=ideal" "box2d_r=0.04:physics=box2d_radius=0.04" \
               "box2d_r=0.04_capped:physics=box2d_radius=0.04_feasible_target=true"; do
  name=${setting%%:*} dir=${setting#*:}
  mean=$(for s in 1 2; do grep -o '"l2_error_final": [^,]*' "$work/r/runs/${dir}_seed=$s/summary.json"; done |
         awk '{ sum += $2 } END { printf "%.9g", sum / NR }')
  got=$(awk -F, -v n="$name" '$1 == n { printf "%.9g", $11 }' "$rep")
  [[ -n "$mean" && "$mean" == "$got" ]] && ok "$name final_l2_mean = mean of its summaries ($got)" || fail "$name final_l2_mean $got != $mean"
done
[[ -s "$work/r/compare.png" && $(grep -c '^| box2d' "$work/r/report.md") -eq 6 ]] && ok "report.md and compare.png" || fail "report.md / compare.png"
# Every radius has its capped twin: labelled in report.csv and report.md, its runs on the capped
# target (--feasible-target, summary.json packing.capped where the target asks for too much), reachable.
for r in 0.02 0.04 0.048; do
  awk -F, -v n="box2d_r=${r}_capped" -v r="$r" '$1 == n { found = 1; exit !($2 == "box2d" && $3 == r && $6 == "capped" && $8 == "yes") }
      END { exit !found }' "$rep" && ok "capped row for r = $r" || fail "capped row for r = $r: $(grep "box2d_r=${r}_capped," "$rep")"
  awk -F, -v n="box2d_r=$r" '$1 == n { found = 1; exit !($6 == "given") } END { exit !found }' "$rep" || fail "row r = $r is not labelled 'given'"
  grep -q "^| box2d_r=${r}_capped | .* | \*\*capped\*\* | " "$work/r/report.md" || fail "report.md: no capped row for r = $r"
  grep -qx 'feasible-target=true' "$work/r/runs/physics=box2d_radius=${r}_feasible_target=true_seed=1/command.txt" ||
    fail "the capped runs of r = $r were not given feasible-target=true"
done
grep -q '"capped": true' "$work/r/runs/physics=box2d_radius=0.048_feasible_target=true_seed=1/summary.json" &&
  ok "the densest capped run capped its target" || fail "r = 0.048 capped run: packing.capped is not true"
grep -q 'box2d_r=0.04_capped (32%, target capped)' "$work/r/compare.svg" && ok "compare.svg legend names the capped curve" ||
  fail "compare.svg legend: no capped entry"
# The report says what ran: the overrides, the duration and the version; feasibility per Box2D row.
grep -q 'Overrides and duration: `robots=64`, `duration=0.4`. swarmfield [0-9]' "$work/r/report.md" && ok "report.md records the overrides and the version" || fail "report.md overrides: $(grep Overrides "$work/r/report.md")"
awk -F, 'NR > 1 && $2 == "box2d" && !($8 == "yes" || $8 == "no") { bad = 1 } END { exit bad }' "$rep" && ok "feasibility on every box2d row" || fail "feasibility column"
err=$("$bin/robustness" --seeds 2 --duration 0.4 --set robots=64 --out "$work/r" 2>&1); rc=$?
[[ $rc -eq 0 && "$err" == *"0 ran, 14 already done"* ]] && ok "robustness restart runs nothing" || fail "robustness restart: $err"
err=$("$bin/robustness" --set radius=0.1 2>&1); rc=$?
[[ $rc -eq 2 && "$err" == *"set by robustness"* ]] && ok "robustness --set radius refused" || fail "robustness --set radius rc=$rc: $err"
err=$("$bin/robustness" --set feasible-target=true 2>&1); rc=$?
[[ $rc -eq 2 && "$err" == *"set by robustness"* ]] && ok "robustness --set feasible-target refused" || fail "robustness --set feasible-target rc=$rc: $err"

[[ $failures -eq 0 ]] && echo "all sweep/robustness CLI checks passed" || echo "$failures failure(s)"
exit $((failures > 0))
