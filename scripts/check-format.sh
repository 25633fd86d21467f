#!/usr/bin/env bash
# Every C++ source and header of the repository as .clang-format formats it (clang-format 14,
# Debian 12's): prints the files that differ and exits 1, or exits 0. Run by ctest
# (style_clang_format); `git ls-files '*.cc' '*.h' | xargs clang-format -i` formats them.
#   bash scripts/check-format.sh
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
format="$(command -v clang-format-14 || command -v clang-format || true)"
if [[ -z "$format" ]]; then
  echo "check-format: clang-format is not installed (apt-get install clang-format)" >&2
  exit 2
fi
cd "$root"
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files '*.cc' '*.h')
else
  mapfile -t files < <(find app bench core render storage tests fuzz -name '*.cc' -o -name '*.h' 2>/dev/null)
fi
differing=()
for f in "${files[@]}"; do
  [[ -f "$f" ]] || continue
  "$format" --dry-run -Werror "$f" >/dev/null 2>&1 || differing+=("$f")
done
if (( ${#differing[@]} > 0 )); then
  echo "check-format: ${#differing[@]} of ${#files[@]} files differ from .clang-format's layout:" >&2
  printf '  %s\n' "${differing[@]}" >&2
  echo "format them with: clang-format -i FILE..." >&2
  exit 1
fi
echo "check-format: ${#files[@]} files as .clang-format lays them out"
