# bash completion for fjtune: subcommands, their flags, and the values of the flags that take a
# file, a folder or one of a few words. Installed to share/bash-completion/completions/fjtune;
# to try it from the repository: source scripts/fjtune-completion.bash
_fjtune() {
  local cur prev words cword
  if declare -F _init_completion >/dev/null; then
    _init_completion || return
  else
    cur=${COMP_WORDS[COMP_CWORD]}
    prev=${COMP_WORDS[COMP_CWORD - 1]}
    words=("${COMP_WORDS[@]}")
    cword=$COMP_CWORD
  fi

  local commands="simulate analyze identify robustness tune study config"
  local scenario="--config --set --help"
  local -A flags=(
    [simulate]="$scenario --controller --gains --out --log-every --experiment --force"
    [identify]="$scenario --log --columns --counts-per-rev --validate --max-samples --windows --free --fix --truth --out --segment --loss --loss-scale --max-iterations --current-delay --max-current-delay --substeps --force"
    [robustness]="$scenario --controllers --gains --candidate --samples --seed --analyses --out --force"
    [tune]="$scenario --controller --out --robust --seed --joint --design --cost --force"
    [study]="$scenario --out --force"
    [config]="$scenario --keys --format"
    [analyze]="$scenario --controller --gains --out --at --force"
  )

  local command="" i
  for ((i = 1; i < cword; i++)); do
    if [[ " $commands " == *" ${words[i]} "* ]]; then
      command=${words[i]}
      break
    fi
  done

  if [[ -z $command ]]; then
    COMPREPLY=($(compgen -W "$commands --help --version" -- "$cur"))
    return
  fi

  case $prev in
    --config | --truth)
      COMPREPLY=($(compgen -f -X '!*.toml' -- "$cur") $(compgen -d -- "$cur"))
      return ;;
    --gains)
      COMPREPLY=($(compgen -f -X '!*.json' -- "$cur") $(compgen -d -- "$cur"))
      return ;;
    --log | --validate)
      COMPREPLY=($(compgen -f -X '!*.csv' -- "$cur") $(compgen -d -- "$cur"))
      return ;;
    --out)
      COMPREPLY=($(compgen -d -- "$cur"))
      return ;;
    --controller)
      COMPREPLY=($(compgen -W "pi smc ismc sta pdg sfb composite" -- "$cur"))
      return ;;
    --controllers)
      COMPREPLY=($(compgen -W "pi,smc pi,smc,ismc,sta pi smc ismc sta" -- "$cur"))
      return ;;
    --design)
      COMPREPLY=($(compgen -W "bound" -- "$cur"))
      return ;;
    --cost)
      COMPREPLY=($(compgen -W "motor link" -- "$cur"))
      return ;;
    --loss)
      COMPREPLY=($(compgen -W "none huber cauchy" -- "$cur"))
      return ;;
    --format)
      COMPREPLY=($(compgen -W "table markdown" -- "$cur"))
      return ;;
    --analyses)
      COMPREPLY=($(compgen -W "sweeps,montecarlo,worst,margins montecarlo sweeps worst margins" -- "$cur"))
      return ;;
    --set | --candidate | --at | --free | --fix | --log-every | --segment | --loss-scale | --max-iterations | --samples | --seed | --columns | --counts-per-rev | --max-samples | --windows | --current-delay | --max-current-delay | --substeps)
      return ;;  # a value the user types
  esac

  COMPREPLY=($(compgen -W "${flags[$command]}" -- "$cur"))
}
complete -F _fjtune fjtune
