#!/usr/bin/env bash
# Shell completion and manual pages of `perch`, checked against `perch --help` text (the
# commands and options a user reads there): bash completion run in a real bash for every
# command's options, zsh's script loaded by zsh's own completion system, man pages
# rendered by groff without a warning and listing every option.
# Usage: completion_cli_test.sh PATH/TO/perch
set -u
perch=$1
. "$(dirname "$0")/cli_testlib.sh"

# The commands and each command's options, read off --help.
commands=$("$perch" --help | awk '/^Subcommands:/{on=1; next} on && /^  [a-z]/{print $1}')
[ "$(echo "$commands" | wc -w)" -ge 14 ] || fail "could not read the commands off perch --help: $commands"
options_of() { "$perch" "$1" --help | grep -oE '^ +(-[a-z], )?--[a-z][a-z-]*' | grep -oE -- '--[a-z-]+' | sort -u; }

# --- bash ---------------------------------------------------------------------------------
"$perch" completion bash >"$tmp/perch.bash" || fail "perch completion bash"
complete_bash() {  # words... -> the completions, one per line
  bash -c 'source "$1"; shift; COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1)); _perch; printf "%s\n" "${COMPREPLY[@]}"' \
    _ "$tmp/perch.bash" "$@"
}
got=$(complete_bash perch "" | sort)
missing=$(comm -23 <(echo "$commands" | sort) <(echo "$got"))
[ -z "$missing" ] && ok "bash: every command completes" || fail "bash: commands missing: $missing"
[ "$(complete_bash perch ru)" = run ] && ok "bash: 'perch ru' -> run" || fail "bash: 'perch ru' -> $(complete_bash perch ru)"
bad=""
for c in $commands; do
  got=$(complete_bash perch "$c" -- | sort)
  missing=$(comm -23 <(options_of "$c") <(echo "$got"))
  [ -z "$missing" ] || bad="$bad $c:$(echo $missing)"
done
[ -z "$bad" ] && ok "bash: every option of every command completes" || fail "bash: options missing:$bad"
[ "$(complete_bash perch run --re)" = --resume ] && ok "bash: 'perch run --re' -> --resume" || fail "bash: --re"
[ "$(complete_bash perch simulate --surface "" | tr '\n' ' ')" = "vertical inverted floor 90 135 " ] \
  && ok "bash: --surface values" || fail "bash: --surface -> $(complete_bash perch simulate --surface "")"
mkdir -p "$tmp/sweeps" && touch "$tmp/sweeps/wall.yaml"
[ "$(complete_bash perch run "$tmp/sweeps/wa")" = "$tmp/sweeps/wall.yaml" ] \
  && [ "$(complete_bash perch run x.yaml --out "$tmp/swe")" = "$tmp/sweeps" ] \
  && ok "bash: files for the sweep and --out" || fail "bash: file completion"
[ -z "$(complete_bash perch run --threads "")" ] && ok "bash: nothing offered for a number" || fail "bash: --threads"
! complete_bash perch run -- | grep -qx -- --samples && ok "bash: the deprecated --samples is not offered" \
  || fail "bash offers --samples"

# --- zsh: the function is loaded by compinit from $fpath, and lists every command/option ---
mkdir -p "$tmp/zfunc"
"$perch" completion zsh >"$tmp/zfunc/_perch" || fail "perch completion zsh"
zsh -n "$tmp/zfunc/_perch" && ok "zsh: script parses" || fail "zsh: syntax"
# Real completion in an interactive zsh on a pseudo-terminal (zpty): what the line reads
# after <TAB>.
cat >"$tmp/zcomplete.zsh" <<'ZSH'
zmodload zsh/zpty
zpty z "zsh -f -i"
zpty -w z "PS1='%% '; fpath=($1 \$fpath); autoload -Uz compinit; compinit -u -d $2; zstyle ':completion:*' menu no; print READY"
out=""
for i in {1..100}; do zpty -r -t z chunk && out+=$chunk; [[ $out == *$'\n'READY* ]] && break; sleep 0.1; done
zpty -w -n z $3$'\t'
sleep 1.5
out=""
while zpty -r -t z chunk; do out+=$chunk; done
print -r -- "$out"
zpty -d z
ZSH
zsh_complete() { timeout 60 zsh -f "$tmp/zcomplete.zsh" "$tmp/zfunc" "$tmp/zdump" "$1" | tr -d '\r' | sed 's/\x1b\[[0-9;?]*[a-zA-Z]//g' | tail -1; }
out=$(zsh_complete "perch ru")
echo "$out" | grep -q "perch run $" && ok "zsh: 'perch ru<TAB>' -> perch run" || { fail "zsh: command completion"; echo "$out" | tail -c 200; }
out=$(zsh_complete "perch run --res")
echo "$out" | grep -q -- "perch run --resume $" && ok "zsh: 'perch run --res<TAB>' -> --resume" || { fail "zsh: option completion"; echo "$out" | tail -c 200; }
out=$(zsh_complete "perch simulate --gripper micro")
echo "$out" | grep -q -- "--gripper microspine $" && ok "zsh: --gripper values" || { fail "zsh: --gripper"; echo "$out" | tail -c 200; }
bad=""
for c in $commands; do
  for o in $(options_of "$c"); do grep -q -- "'\*\?$o\[" "$tmp/zfunc/_perch" || bad="$bad $c$o"; done
done
[ -z "$bad" ] && ok "zsh: every option of every command has a spec" || fail "zsh: missing specs:$bad"

# --- man pages ------------------------------------------------------------------------------
"$perch" manpages "$tmp/man" || fail "perch manpages"
bad=""
for page in perch $(for c in $commands; do echo "perch-$c"; done); do
  f="$tmp/man/$page.1"
  [ -s "$f" ] || { bad="$bad $page(missing)"; continue; }
  warnings=$(groff -man -Tutf8 -ww -z "$f" 2>&1)
  [ -z "$warnings" ] || bad="$bad $page(groff: $warnings)"
done
for c in $commands; do
  text=$(MANWIDTH=200 man -l -P cat "$tmp/man/perch-$c.1" 2>/dev/null | sed 's/\x1b\[[0-9;]*m//g; s/.\x08//g')
  for o in $(options_of "$c"); do echo "$text" | grep -q -- "$o" || bad="$bad perch-$c:$o"; done
  echo "$text" | grep -q "$("$perch" "$c" --help | head -1 | cut -c1-40)" || bad="$bad perch-$c:description"
done
MANWIDTH=200 man -l -P cat "$tmp/man/perch.1" | grep -q "perch-run(1)" || bad="$bad perch.1:see-also"
[ -z "$bad" ] && ok "man pages: one per command, groff-clean, every option and description" || fail "man pages:$bad"

finish "completion cli"
