#!/usr/bin/env bash
# clang-tidy (.clang-tidy: the bug-prone checks, no function over 80 lines) over every .cpp of
# src/, executive/, daemon/, tools/ and python/src, in parallel, with the flags of the build
# (compile_commands.json of build/release, and of build/python/* for python/src). Fails on any
# finding; a finding in a header counts once.
#   scripts/tidy.sh [--build DIR] [--exclude REGEX]... [--show-excluded]
# --exclude: leave out the files whose path (relative to the repository) matches the extended
#   regular expression REGEX, and the findings in them (headers too); --show-excluded lists
#   those findings instead of only counting them. Run scripts/configure.sh and build first
#   (the generated LCM headers).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$here"
build=build/release
excludes=()
show_excluded=0
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --exclude) excludes+=("$2"); shift 2 ;;
    --show-excluded) show_excluded=1; shift ;;
    *) echo "tidy.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
tidy=$(command -v clang-tidy-14 || command -v clang-tidy || true)
if [ -z "$tidy" ]; then
  echo "tidy.sh: no clang-tidy-14 or clang-tidy on PATH (scripts/setup.sh installs it)" >&2
  exit 2
fi
if [ ! -f "$build/compile_commands.json" ]; then
  echo "tidy.sh: no $build/compile_commands.json (run scripts/configure.sh $build)" >&2
  exit 2
fi

excluded() {  # excluded PATH: 0 if PATH (relative) matches an --exclude
  local pattern
  for pattern in ${excludes[@]+"${excludes[@]}"}; do
    if [[ "$1" =~ $pattern ]]; then return 0; fi
  done
  return 1
}

# The build folder whose compile_commands.json has FILE (absolute), or nothing.
python_db=$(ls -d build/python/*/compile_commands.json 2>/dev/null | head -n 1 || true)
database_of() {
  if grep -qF "\"file\": \"$1\"" "$build/compile_commands.json"; then
    echo "$build"
  elif [ -n "$python_db" ] && grep -qF "\"file\": \"$1\"" "$python_db"; then
    dirname "$python_db"
  fi
}

jobs=()
missing=()
skipped=0
while IFS= read -r file; do
  if excluded "$file"; then skipped=$((skipped + 1)); continue; fi
  db=$(database_of "$here/$file")
  if [ -z "$db" ]; then missing+=("$file"); continue; fi
  jobs+=("$db" "$here/$file")
done < <(git ls-files -- 'src/*.cpp' 'executive/*.cpp' 'daemon/*.cpp' 'tools/*.cpp' 'python/src/*.cpp')
if [ ${#missing[@]} -gt 0 ]; then
  echo "tidy.sh: not in a compile_commands.json (built by no target here): ${missing[*]}" >&2
  exit 2
fi

logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
started=$(date +%s)
# One clang-tidy per file (sh -c gets: clang-tidy, the log folder, a database, a file), its
# diagnostics into a log per file.
printf '%s\0%s\0' "${jobs[@]}" |
  xargs -0 -n 2 -P "$(nproc)" sh -c \
    '"$0" -p "$2" --quiet -warnings-as-errors="*" "$3" >"$1/$(echo "$3" | tr / _).log" 2>&1 || true' \
    "$tidy" "$logs"
elapsed=$(( $(date +%s) - started ))

findings=$(cat "$logs"/*.log 2>/dev/null |
  grep -E '^/[^:]+:[0-9]+:[0-9]+: (warning|error): ' | sort -u || true)
open=()
hidden=()
while IFS= read -r line; do
  [ -n "$line" ] || continue
  path=${line%%:*}
  relative=${path#"$here"/}
  if excluded "$relative"; then hidden+=("${line#"$here"/}"); else open+=("${line#"$here"/}"); fi
done <<<"$findings"

files=$(( ${#jobs[@]} / 2 ))
if [ ${#hidden[@]} -gt 0 ]; then
  echo "tidy.sh: ${#hidden[@]} findings in excluded files (--exclude), not counted"
  if [ $show_excluded -eq 1 ]; then printf '  %s\n' "${hidden[@]}"; fi
fi
if [ ${#open[@]} -gt 0 ]; then
  printf '%s\n' "${open[@]}"
  echo "tidy.sh: ${#open[@]} findings in $files files ($skipped excluded), ${elapsed} s" >&2
  exit 1
fi
echo "tidy.sh: clean, $files files ($skipped excluded), ${elapsed} s"
