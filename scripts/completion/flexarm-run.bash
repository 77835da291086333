# SPDX-License-Identifier: GPL-3.0-or-later
# bash completion for flexarm-run and flexarm-plot-trace (installed by make install into
# share/bash-completion/completions/).  Completes the subcommands, each one's options, config
# keys after --set (from `flexarm-run config-doc --list-keys`) and files.

_flexarm_run()
{
    local cur prev cmd i w opts
    COMPREPLY=()
    cur=${COMP_WORDS[COMP_CWORD]}
    prev=${COMP_WORDS[COMP_CWORD-1]}
    [ "$cur" = "=" ] && cur=""
    [ "$prev" = "=" ] && [ "$COMP_CWORD" -ge 2 ] && prev=${COMP_WORDS[COMP_CWORD-2]}
    cmd=""
    for ((i = 1; i < COMP_CWORD; i++)); do
        w=${COMP_WORDS[i]}
        case $w in
            run|design|analyze|identify|sweep|config-doc|rig|virtual-rig|help|version) cmd=$w; break ;;
            -*) ;;
            *) cmd=run; break ;;   # flexarm-run CONFIG: run
        esac
    done
    case $prev in
        --vary)
            local keys
            keys=$("${COMP_WORDS[0]}" config-doc --list-keys 2>/dev/null)
            compopt -o nospace 2>/dev/null
            COMPREPLY=($(compgen -W "$keys" -S = -- "$cur"))
            return 0 ;;
        --plan|--merge)
            COMPREPLY=($(compgen -d -- "$cur")); return 0 ;;
        --program)
            COMPREPLY=($(compgen -f -- "$cur")); return 0 ;;
        --set)
            local keys
            keys=$("${COMP_WORDS[0]}" config-doc --list-keys 2>/dev/null)
            compopt -o nospace 2>/dev/null
            COMPREPLY=($(compgen -W "$keys" -S = -- "$cur"))
            # a key already followed by '=': complete nothing (the value is free text)
            return 0 ;;
        --out)
            COMPREPLY=($(compgen -d -- "$cur")); return 0 ;;
        --json)
            COMPREPLY=(- $(compgen -f -X '!*.json' -- "$cur") $(compgen -d -S / -- "$cur"))
            compopt -o nospace 2>/dev/null; return 0 ;;
        --modes|--friction|--current-step)
            COMPREPLY=($(compgen -f -X '!*.csv' -- "$cur") $(compgen -d -S / -- "$cur"))
            compopt -o nospace 2>/dev/null; return 0 ;;
        --device)
            COMPREPLY=($(compgen -f -- "${cur:-/dev/tty}")); return 0 ;;
        --cpu)
            COMPREPLY=($(compgen -W "$(seq 0 $(($(getconf _NPROCESSORS_ONLN 2>/dev/null || echo 1) - 1)))" -- "$cur")); return 0 ;;
        --emit-header)
            COMPREPLY=($(compgen -f -X '!*.h' -- "$cur") $(compgen -d -S / -- "$cur"))
            compopt -o nospace 2>/dev/null; return 0 ;;
        --fault)
            COMPREPLY=($(compgen -W "drop: corrupt: stall: disconnect fault fault:sensor fault:estop ignore noise: encoder:" -- "$cur"))
            compopt -o nospace 2>/dev/null; return 0 ;;
    esac
    case $cmd in
        "") opts="run design analyze identify sweep config-doc rig virtual-rig help version --help --version" ;;
        run) opts="--out --set --quiet --device --realtime --live" ;;
        design) opts="--emit-header --cmsis --json --set --quiet" ;;
        identify) opts="--modes --friction --current-step --out --set --quiet" ;;
        analyze) opts="--out --set --quiet" ;;
        sweep) opts="--vary --samples --jobs --seed --out --plan --program --merge --set --quiet" ;;
        config-doc) opts="--man" ;;
        rig) opts="--device --out --cpu --set --accept-design-mismatch --clear-fault --live --quiet" ;;
        virtual-rig) opts="--pty --device --lockstep --fault --start-angle --sessions --cpu --set --quiet" ;;
        *) return 0 ;;
    esac
    if [[ $cur == -* ]]; then
        COMPREPLY=($(compgen -W "$opts" -- "$cur"))
    elif [ -z "$cmd" ]; then
        COMPREPLY=($(compgen -W "$opts" -- "$cur") $(compgen -f -X '!*.ini' -- "$cur") $(compgen -d -S / -- "$cur"))
        compopt -o nospace 2>/dev/null
        [ ${#COMPREPLY[@]} -eq 1 ] && [[ ${COMPREPLY[0]} != */ ]] && COMPREPLY=("${COMPREPLY[0]} ")
    elif [ "$cmd" != config-doc ]; then
        COMPREPLY=($(compgen -f -X '!*.ini' -- "$cur") $(compgen -d -S / -- "$cur"))
        compopt -o nospace 2>/dev/null
        [ ${#COMPREPLY[@]} -eq 1 ] && [[ ${COMPREPLY[0]} != */ ]] && COMPREPLY=("${COMPREPLY[0]} ")
    fi
    return 0
}

_flexarm_plot_trace()
{
    local cur=${COMP_WORDS[COMP_CWORD]}
    if [ "$COMP_CWORD" -eq 1 ]; then
        COMPREPLY=($(compgen -f -X '!*.csv' -- "$cur") $(compgen -d -S / -- "$cur"))
    else
        COMPREPLY=($(compgen -d -S / -- "$cur"))
    fi
    compopt -o nospace 2>/dev/null
    [ ${#COMPREPLY[@]} -eq 1 ] && [[ ${COMPREPLY[0]} != */ ]] && COMPREPLY=("${COMPREPLY[0]} ")
    return 0
}

complete -F _flexarm_run flexarm-run
complete -F _flexarm_plot_trace flexarm-plot-trace plot-trace
