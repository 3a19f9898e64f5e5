#!/usr/bin/env bash
# The batched loop's laws run on the lanes scalar (src/core/lanes-inl.h): the laws' templates are
# compiled for the baseline instruction set and must be inlined, whole, into the kernel's
# per-target LawStep (flattened). A law function left out of line would take and return the
# target's vectors under the baseline's calling convention: wrong results or a crash. So no
# function whose signature carries a lanes value may be defined in the library but the lanes'
# own operations (namespace batch_detail::lanes) and the kernel's (namespace batch_detail::joints<NJ>),
# both compiled for their target. Exit 77 (skipped) for a library without the kernel.
# Usage: test_lane_symbols.sh libfjtune_core.a
set -euo pipefail
lib=$1
symbols=$(nm --defined-only "$lib" 2>/dev/null | awk 'NF == 3 && $2 ~ /^[TtWw]$/ { print $3 }')
if ! grep -q 'LawStep' <<<"$symbols"; then
  echo "no batched kernel in $lib (built without Highway, or instrumented): nothing to check"
  exit 77
fi
# Mangled: a lanes value in the signature is the nested name ...12batch_detail5lanes...; the
# allowed functions are named inside batch_detail::lanes or batch_detail::joints<NJ>.
outside=$(grep '12batch_detail5lanes' <<<"$symbols" |
          grep -Ev '^_ZNK?6fjtune12batch_detail(5lanes|7joints[0-9])' || true)
if [[ -n "$outside" ]]; then
  echo "functions on the lanes scalar compiled outside the kernel's per-target code (not inlined into LawStep):"
  c++filt <<<"$outside" | sed -n 1,20p
  exit 1
fi
echo "ok: $(grep -c LawStep <<<"$symbols") LawStep instances; no law function on the lanes scalar left out of line"
