#!/usr/bin/env bash
# Mpi.RanksThatResolvedDifferentInputsAreRefused (issue 26): an MPMD launch whose ranks resolved
# different configurations (a stale copy of the config on one node, another --samples) or read
# different files is refused, exit 2, naming the rank and the key or file, before any work and
# without an output folder. Skipped (exit 77) where mpirun is missing.
#   test_mpi_mismatch.sh FJTUNE WORK_DIR
set -euo pipefail
fjtune=$1
work=$2
command -v mpirun > /dev/null || { echo "SKIP: mpirun not found: the MPMD launch cannot be tested here"; exit 77; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1  # CI runs as root
export OMPI_MCA_btl=self,vader  # one machine: shared memory, no network
fail() { echo "FAIL: $*" >&2; exit 1; }

rm -rf "$work"
mkdir -p "$work"
cd "$work"
printf '[plant]\nJm = 1.9e-5\n' > a.toml
printf '[plant]\nJm = 2.5e-5\n' > b.toml
printf '# the same keys as a.toml, another file\n[plant]\nJm = 1.9e-5\n' > c.toml
rob=(robustness --set robustness.worst_evaluations=20 --set robustness.sweep_points=3 --out rob)

# `expect_refused WHAT -- MPMD arguments`: exit 2, the message WHAT, no folder written.
expect_refused() {
  local what=$1
  shift 2
  set +e
  mpirun --allow-run-as-root --oversubscribe "$@" > out.txt 2>&1
  local rc=$?
  set -e
  [[ $rc == 2 ]] || fail "exit $rc, expected 2, for: $* : $(cat out.txt)"
  grep -qF -- "$what" out.txt || fail "no '$what' in: $(cat out.txt)"
  [[ ! -e rob && ! -e tune ]] || fail "a refused launch wrote its folder"
}

expect_refused "fjtune: error: MPI rank 1 of 2 resolved a different configuration from rank 0: plant.Jm = 2.5e-05 there, 1.9e-05 on rank 0" -- \
  -np 1 "$fjtune" "${rob[@]}" --samples 20 --config a.toml : -np 1 "$fjtune" "${rob[@]}" --samples 20 --config b.toml
expect_refused "MPI rank 1 of 2 resolved a different configuration from rank 0: robustness.samples = 30 there, 20 on rank 0" -- \
  -np 1 "$fjtune" "${rob[@]}" --samples 20 : -np 1 "$fjtune" "${rob[@]}" --samples 30
expect_refused "MPI rank 1 of 2 read a different --config from rank 0: c.toml there, a.toml on rank 0" -- \
  -np 1 "$fjtune" "${rob[@]}" --samples 20 --config a.toml : -np 1 "$fjtune" "${rob[@]}" --samples 20 --config c.toml
expect_refused "MPI rank 2 of 3 resolved a different configuration from rank 0: plant.Jm = 2.5e-05 there" -- \
  -np 2 "$fjtune" tune --robust --out tune --config a.toml : -np 1 "$fjtune" tune --robust --out tune --config b.toml
echo "ok: ranks with different configurations or files are refused, naming the rank and the key or file"
