#!/usr/bin/env bash
# Mpi.ThreeRanksWriteTheSingleProcessFilesByteForByte (issue 13): `mpirun --oversubscribe -np 3
# fjtune robustness …` and `… tune --robust …` against the same command lines in one process, run
# in two folders with the same --out, so that every file can be compared byte for byte; then the
# commands with nothing to split are refused, exit 2, and write nothing.
#   test_mpi.sh FJTUNE WORK_DIR
set -euo pipefail
fjtune=$1
work=$2
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1  # CI runs as root
export OMPI_MCA_btl=self,vader  # one machine: shared memory, no network
fail() { echo "FAIL: $*" >&2; exit 1; }

rm -rf "$work"
mkdir -p "$work/one" "$work/three"
# 300 draws: two rounds of draws (256, then 44), each split three ways.
rob=(robustness --samples 300 --seed 11 --set robustness.worst_evaluations=20 --set robustness.sweep_points=3 --out rob)
tune=(tune --robust --controller smc --seed 5 --set tuning.global_evaluations=40 --set tuning.local_evaluations=20
      --set tuning.starts=2 --out tune)
(cd "$work/one" && "$fjtune" "${rob[@]}" > rob.txt && "$fjtune" "${tune[@]}" > tune.txt)
(cd "$work/three" && mpirun --oversubscribe -np 3 "$fjtune" "${rob[@]}" > rob.txt &&
   mpirun --oversubscribe -np 3 "$fjtune" "${tune[@]}" > tune.txt)
grep -q "simulations on 3 ranks" "$work/three/rob.txt" || fail "robustness did not run on 3 ranks: $(cat "$work/three/rob.txt")"
grep -q ", 3 ranks," "$work/three/tune.txt" || fail "tune did not run on 3 ranks: $(cat "$work/three/tune.txt")"
for f in rob/summary.json rob/samples.csv tune/gains.json tune/history.csv; do
  cmp "$work/one/$f" "$work/three/$f" || fail "$f differs between one process and 3 ranks"
done
# The report too, but for the minute it was written at ("fjtune 0.1.0 (abc1234), 2026-12-16 22:27 UTC.").
diff <(grep -v '^fjtune .* UTC\.$' "$work/one/rob/report.md") <(grep -v '^fjtune .* UTC\.$' "$work/three/rob/report.md") ||
  fail "rob/report.md differs between one process and 3 ranks"
# Only rank 0 printed: one table, not three.
[[ $(grep -c "^robustness of pi, smc" "$work/three/rob.txt") == 1 ]] || fail "more than one rank printed"

cd "$work"
for cmd in "simulate --out sim" "tune --controller pi --out nominal"; do
  set +e
  mpirun --oversubscribe -np 2 "$fjtune" $cmd > refused.txt 2>&1
  rc=$?
  set -e
  [[ $rc == 2 ]] || fail "mpirun -np 2 fjtune $cmd: exit $rc, expected 2: $(cat refused.txt)"
  grep -q "fjtune: error: .*without mpirun" refused.txt || fail "no reason given for $cmd: $(cat refused.txt)"
done
[[ ! -e sim && ! -e nominal ]] || fail "a refused command wrote its folder"
echo "ok: robustness and tune --robust on 3 ranks are the single process's files byte for byte"
