#!/usr/bin/env bash
# clang-format (.clang-format) over the C++ sources of the repository.
#   scripts/format.sh --check   list the files clang-format would change (exit 1 if any)
#   scripts/format.sh FILE...   format these files in place
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
format=$(command -v clang-format-14 || command -v clang-format || true)
if [ -z "$format" ]; then
  echo "format.sh: no clang-format-14 or clang-format on PATH (scripts/setup.sh installs it)" >&2
  exit 2
fi
if [ "${1:-}" != "--check" ]; then
  if [ $# -eq 0 ]; then echo "usage: scripts/format.sh --check | FILE..." >&2; exit 2; fi
  exec "$format" -i "$@"
fi
unformatted=0
while IFS= read -r file; do
  if ! "$format" --dry-run -Werror "$file" >/dev/null 2>&1; then
    echo "$file"
    unformatted=$((unformatted + 1))
  fi
done < <(git ls-files -- '*.cpp' '*.hpp' '*.h')
if [ $unformatted -gt 0 ]; then
  echo "format.sh: $unformatted files not formatted (scripts/format.sh FILE... formats them)" >&2
  exit 1
fi
echo "format.sh: every file formatted"
