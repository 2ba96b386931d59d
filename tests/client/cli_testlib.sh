# Shared by the CLI script tests: a scratch directory removed on exit, and ok/fail lines
# counted into $fails (source it, then end with `finish NAME`).
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL $*"; fails=$((fails+1)); }
ok() { echo "ok   $*"; }
finish() {
  if [ "$fails" = 0 ]; then echo "$1: all passed"; else echo "$1: $fails failed"; exit 1; fi
}
