#!/usr/bin/env bash
# Shell scripts of CI and the tests must not end a pipe early under pipefail:
# `producer | head -5` (or `| grep -q`, `| grep -m`) closes the pipe after
# the first lines, the producer dies of SIGPIPE (exit 141) once its output
# passes one pipe write, and pipefail with `set -e` ends the script without
# a word. Whether that happens depends on how much the producer writes (a
# long data path, a growing data set), so it passes here and fails in CI.
# Read the whole input instead (`| awk 'NR <= 5'`, `| sed -n 1,5p`, or
# grep -q on a here-string).
#   check_scripts.sh <source dir>
set -euo pipefail
src=$1
status=0
while IFS= read -r -d '' f; do
  grep -q 'pipefail' "$f" || continue
  if hits=$(grep -nE '\|[[:space:]]*(head|grep[^|]*-[a-zA-Z]*[qm])\b' "$f" | grep -v '^[0-9]*:[[:space:]]*#'); then
    echo "$f: a pipe that ends early under pipefail (SIGPIPE, exit 141):"
    echo "$hits"
    status=1
  fi
done < <(find "$src/.ci" "$src/tests" "$src/bench" -type f \( -name '*.sh' -o -path '*/.ci/*' \) -print0)
[ $status -eq 0 ] && echo "check_scripts: no pipe ends early under pipefail in .ci/, tests/ or bench/"
exit $status
