#!/usr/bin/env bash
# The bash completion of legcal (host/cli/dist/legcal.bash-completion) against the real program: subcommands,
# a subcommand's options, an option's choices, nothing for a numeric option, file names for a path option.
# usage: completion.sh LEGCAL COMPLETION_FILE
set -euo pipefail
bin="$1"
# shellcheck source=/dev/null
source "$2"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
touch "$dir/walk.csv"
fail() { echo "FAIL: $*" >&2; exit 1; }
# complete WORD...: COMPREPLY for the last word, joined by spaces.
complete_words() {
  COMP_WORDS=("$bin" "$@")
  COMP_CWORD=$((${#COMP_WORDS[@]} - 1))
  _legcal
  echo "${COMPREPLY[*]}"
}
expect() {
  local want="$1" got
  shift
  got="$(complete_words "$@")"
  [ "$got" = "$want" ] || fail "legcal $*<TAB>: got '$got', want '$want'"
  echo "ok: legcal $*<TAB> -> $got"
}
expect calibrate calib
expect "--version" --vers
expect "--method" calibrate --meth
expect "coupled" calibrate --method cou
expect "seel seel-corrected" calibrate -m seel
expect "" devices --wait-for ""
expect "$dir/walk.csv" calibrate --input "$dir/wa"
# Every subcommand --help lists is offered.
subs="$("$bin" --help | awk '/^Subcommands:/ { s = 1; next } s && /^  [^ ]/ { print $1 }' | paste -sd' ' -)"
[ -n "$subs" ] || fail "no subcommands in legcal --help"
expect "$subs" ""
