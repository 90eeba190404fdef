#!/usr/bin/env bash
# One run across MPI ranks (scenarios/ranks.hpp, docs/usage.md "One run across MPI ranks"):
#  1. `mpirun -np 2 transport ... --physics-regions 4` is bitwise the same 4 strips on threads
#     (summary.json's final positions hash, metrics.csv byte for byte), with robots crossing the
#     ranks' cut and the cuts rebalanced; 3 ranks too; -np 1 is the one-process run;
#  2. only rank 0 writes;
#  3. a stop on one rank (SIGTERM to rank 1 alone) and a failure on another (rank 0's disk full)
#     end the run on every rank, run.json saying which and why; a rank given another command line
#     is refused; a run that cannot be split is refused with the reason.
# Usage: mpi_run_test.sh BIN_DIR MPIEXEC
set -u
bin=$(realpath "$1")
mpiexec=${2:-mpirun}
exe="$bin/transport"
if ! command -v "$mpiexec" > /dev/null; then
  echo "FAIL: no $mpiexec: the MPI runtime is a dependency (scripts/install-deps installs openmpi-bin)"
  exit 1
fi
if ! ldd "$exe" | grep -q libmpi; then
  echo "FAIL: $exe is not linked with MPI (configure with SWARM_WITH_MPI=ON)"
  exit 1
fi
launch=("$mpiexec" --oversubscribe)
[[ $(id -u) -eq 0 ]] && launch+=(--allow-run-as-root)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
ok() { echo "ok ($SECONDS s): $*"; }
field() { python3 -c 'import json,sys; d=json.load(open(sys.argv[1]))
for k in sys.argv[2].split("."): d=d[k]
print(d)' "$1" "$2" 2>/dev/null; }

# 1,024 robots from a uniform start into the paper's two blobs: they cross the middle cut (rank 0's
# strips | rank 1's) and the strips' counts drift until the cuts move.
run=(--quiet --physics-regions 4 --duration 1.5 --seed 5)

"$exe" "${run[@]}" --out "$work/threads"; rc=$?
[[ $rc -eq 0 ]] || fail "threads run rc=$rc"
"${launch[@]}" -np 2 "$exe" "${run[@]}" --out "$work/ranks2" 2> "$work/ranks2.txt"; rc=$?
[[ $rc -eq 0 && $(field "$work/ranks2/run.json" state) == complete ]] || fail "2 ranks rc=$rc: $(cat "$work/ranks2.txt")"
hash=$(field "$work/threads/summary.json" final_positions_hash)
migrations=$(field "$work/threads/summary.json" partition.migrations)
rebalances=$(field "$work/threads/summary.json" partition.rebalances)
[[ ${migrations:-0} -gt 50 && ${rebalances:-0} -ge 1 ]] \
  && ok "the strips on threads: $migrations migrations, $rebalances rebalances" \
  || fail "the run does not exercise the cuts: migrations ${migrations:-?}, rebalances ${rebalances:-?}"
[[ -n $hash && $(field "$work/ranks2/summary.json" final_positions_hash) == "$hash" ]] \
  && ok "2 ranks: final positions hash $hash, as on threads" \
  || fail "2 ranks: hash $(field "$work/ranks2/summary.json" final_positions_hash) against $hash on threads"
cmp -s "$work/threads/metrics.csv" "$work/ranks2/metrics.csv" && ok "2 ranks: metrics.csv byte for byte" \
  || fail "2 ranks: metrics.csv differs: $(diff "$work/threads/metrics.csv" "$work/ranks2/metrics.csv" | head -4)"
[[ $(field "$work/ranks2/summary.json" partition.migrations) == "$migrations" ]] || fail "2 ranks: other migrations"
halo=$(field "$work/ranks2/summary.json" partition.across_ranks.halo_bytes_per_period)
[[ $halo == \[*,*\] && $halo != *"[0,"* && $halo != *", 0]" ]] && ok "2 ranks: halo bytes a period $halo" \
  || fail "2 ranks: halo bytes a period '$halo'"
# Rank 1 writing too would take the directory's lock or leave a stale-* copy beside it.
[[ $(ls "$work/ranks2") == "$(ls "$work/threads")" && -z $(ls -d "$work"/stale-* "$work"/*/stale-* 2> /dev/null) ]] \
  && ok "2 ranks: the outputs of one run, written once ($(ls "$work/ranks2" | wc -l) files)" \
  || fail "2 ranks: other outputs than the run on threads: $(ls "$work/ranks2") / $(ls "$work")"

"${launch[@]}" -np 3 "$exe" "${run[@]}" --out "$work/ranks3" 2> "$work/ranks3.txt"; rc=$?
[[ $rc -eq 0 && $(field "$work/ranks3/summary.json" final_positions_hash) == "$hash" ]] \
  && cmp -s "$work/threads/metrics.csv" "$work/ranks3/metrics.csv" \
  && ok "3 ranks (strips 1 + 1 + 2): the same run" || fail "3 ranks rc=$rc: $(cat "$work/ranks3.txt")"

"$exe" --quiet --duration 0.5 --seed 5 --out "$work/one"; rc=$?
"${launch[@]}" -np 1 "$exe" --quiet --duration 0.5 --seed 5 --out "$work/np1"; rc1=$?
[[ $rc -eq 0 && $rc1 -eq 0 && $(field "$work/np1/summary.json" final_positions_hash) == "$(field "$work/one/summary.json" final_positions_hash)" ]] \
  && ok "-np 1 is the one-process run" || fail "-np 1 rc=$rc1"

# ---- a stop on one rank ends every rank -------------------------------------------------------
# Rank 1 is started through a shell that records its pid; SIGTERM goes to it alone.
long=(--quiet --physics-regions 4 --duration 60 --seed 5)
timeout 120 "${launch[@]}" -np 1 "$exe" "${long[@]}" --out "$work/stop" : \
  -np 1 bash -c 'echo $$ > "$0"; exec "$@"' "$work/rank1.pid" "$exe" "${long[@]}" --out "$work/stop" \
  2> "$work/stop.txt" &
mpirun_pid=$!
for _ in $(seq 300); do [[ -s "$work/rank1.pid" && $(wc -l 2> /dev/null < "$work/stop/metrics.csv" || echo 0) -gt 3 ]] && break; sleep 0.1; done
start=$EPOCHREALTIME
kill -TERM "$(cat "$work/rank1.pid")"
wait "$mpirun_pid"; rc=$?
elapsed=$(awk -v a="$start" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.2f", b - a }')
message=$(field "$work/stop/run.json" message)
[[ $rc -eq 143 && $(field "$work/stop/run.json" state) == interrupted && $message == *"signal 15 on rank 1"* \
   && $(field "$work/stop/summary.json" interrupted) == True ]] \
  && ok "SIGTERM to rank 1: every rank stopped in ${elapsed}s, exit 143, run.json: $message" \
  || fail "SIGTERM to rank 1: rc=$rc state $(field "$work/stop/run.json" state) message '$message': $(cat "$work/stop.txt")"

# ---- a failure on rank 0 (its disk full) ends every rank ---------------------------------------
# File size limit on rank 0 alone (timeout: a hang fails, rc 124); MPI's shared-memory files are not written by the ranks (tcp).
timeout 120 "${launch[@]}" --mca btl self,tcp -np 1 bash -c 'ulimit -f 64; trap "" XFSZ; exec "$@"' sh "$exe" "${long[@]}" --trajectory --out "$work/full" : \
  -np 1 "$exe" "${long[@]}" --trajectory --out "$work/full" 2> "$work/full.txt" &
mpirun_pid=$!
wait "$mpirun_pid"; rc=$?
message=$(field "$work/full/run.json" message)
[[ $rc -eq 1 && $(field "$work/full/run.json" state) == failed && $message == *trajectory.csv* ]] \
  && ok "rank 0's disk full: every rank stopped, exit 1, run.json: ${message:0:100}" \
  || fail "rank 0's disk full: rc=$rc state $(field "$work/full/run.json" state) '$message': $(tail -3 "$work/full.txt")"

# ---- refused runs -----------------------------------------------------------------------------
"${launch[@]}" -np 1 "$exe" --quiet --physics-regions 4 --duration 0.2 --out "$work/mismatch" : \
  -np 1 "$exe" --quiet --physics-regions 4 --duration 0.3 --out "$work/mismatch" 2> "$work/mismatch.txt"; rc=$?
[[ $rc -eq 2 && $(field "$work/mismatch/run.json" message) == *"rank 1 runs another configuration"* ]] \
  && ok "a rank with another command line: refused, exit 2" || fail "mismatch rc=$rc: $(cat "$work/mismatch.txt")"
"${launch[@]}" -np 2 "$exe" --quiet --duration 0.2 --out "$work/auto" 2> "$work/auto.txt"; rc=$?
[[ $rc -eq 2 && $(grep -c "needs at least 2 strips" "$work/auto.txt") -eq 1 ]] \
  && ok "1,024 robots, physics-regions auto (1 strip) on 2 ranks: refused once, exit 2" \
  || fail "auto regions on 2 ranks rc=$rc: $(cat "$work/auto.txt")"
"${launch[@]}" -np 2 "$exe" --quiet --plant ideal --duration 0.2 --out "$work/ideal" 2> "$work/ideal.txt"; rc=$?
[[ $rc -eq 2 && $(grep -c "plant 'ideal' runs in one process" "$work/ideal.txt") -eq 1 ]] \
  && ok "plant ideal on 2 ranks: refused, exit 2" || fail "ideal on 2 ranks rc=$rc: $(cat "$work/ideal.txt")"

"${launch[@]}" -np 2 "$bin/crowding" --quiet --duration 0.2 --out "$work/crowding" 2> "$work/crowding.txt"; rc=$?
[[ $rc -eq 2 && $(grep -c "crowding's two runs and their comparison run in one process" "$work/crowding.txt") -eq 2 \
   && ! -e "$work/crowding/compare.md" ]] \
  && ok "crowding on 2 ranks: refused by name, nothing written" || fail "crowding on 2 ranks rc=$rc: $(grep -v warning "$work/crowding.txt" | head -3)"

# ---- a batch tool under mpirun starts runs of their own ------------------------------------------
# Two robustness processes (not an MPI program: each rank runs all of it, into its own directory);
# the scenario runs they start must not take themselves for ranks of the job.
"${launch[@]}" -np 2 bash -c 'exec "$1" --seeds 1 --duration 0.2 --set robots=64 --out "$2/rob$OMPI_COMM_WORLD_RANK"' \
  sh "$bin/robustness" "$work" > "$work/rob.txt" 2>&1; rc=$?
[[ $rc -eq 0 && $(field "$work/rob0/run.json" state) == complete && $(field "$work/rob1/run.json" state) == complete ]] \
  && ok "robustness on 2 ranks of mpirun: its runs are one-process runs" \
  || fail "robustness under mpirun rc=$rc: $(grep -v warning "$work/rob.txt" | head -5)"

[[ $failures -eq 0 ]] && echo "mpi_run_test: all passed" || echo "mpi_run_test: $failures failed"
exit $((failures > 0))
