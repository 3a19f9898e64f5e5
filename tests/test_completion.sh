#!/usr/bin/env bash
# ctest Completion.OffersEveryFlagOfEverySubcommand: the bash completion offers exactly the
# flags each `fjtune <command> --help` lists, and the subcommands.
#   test_completion.sh FJTUNE_EXE COMPLETION_FILE
set -euo pipefail
exe=$1
source "$2"
complete_words() {  # the completions of the words given, the last being completed
  COMP_WORDS=("$@")
  COMP_CWORD=$((${#COMP_WORDS[@]} - 1))
  COMPREPLY=()
  _fjtune
  printf '%s\n' "${COMPREPLY[@]}" | sort -u
}
status=0
commands=$("$exe" --help | awk 'tolower($0) ~ /^subcommands:/ {on = 1; next} on && /^  [a-z]/ {print $1}' | sort -u)
offered=$(complete_words fjtune "" | grep -v '^--' || true)
if [[ "$commands" != "$offered" ]]; then
  echo "subcommands: fjtune --help lists [$(echo $commands)], the completion offers [$(echo $offered)]"
  status=1
fi
for c in $commands; do
  listed=$("$exe" "$c" --help | grep -oE '^ +(-[a-zA-Z],)?--[a-z-]+' | grep -oE -- '--[a-z-]+' | sort -u)
  offered=$(complete_words fjtune "$c" "--")
  if [[ "$listed" != "$offered" ]]; then
    echo "fjtune $c: --help lists [$(echo $listed)], the completion offers [$(echo $offered)]"
    status=1
  fi
done
# The values of every option whose --help lists its choices ({a,b,c}): the registry's controllers,
# --cost, --design and the others, so that a new controller or choice cannot be left out here.
for c in $commands; do
  while read -r flag choices; do
    listed=$(tr ',' '\n' <<< "$choices" | sort -u)
    offered=$(complete_words fjtune "$c" "$flag" "")
    if [[ "$listed" != "$offered" ]]; then
      echo "fjtune $c $flag: --help lists [$(echo $listed)], the completion offers [$(echo $offered)]"
      status=1
    fi
  done < <("$exe" "$c" --help | sed -nE 's/^ +(--[a-z-]+) TEXT:\{([^}]*)\}.*/\1 \2/p')
done
[[ $status -eq 0 ]] && echo "completion matches fjtune --help for: $(echo $commands)"
exit $status
