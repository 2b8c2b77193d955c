#!/usr/bin/env bash
# The package as a user gets it: build the wheel and the sdist, install the wheel (no extras)
# into a fresh venv outside the repository, and from an empty working directory run `demo`
# and one `transfer` of the shipped synthetic clip, with no data directory set; then, when the
# KIT recordings are at $GEODESIC_TRANSFER_DATA (or beside the checkout, ../shared/data), every
# shipped experiment (`reproduce` without the ablation, and `post`) from the installed wheel.
# Usage: scripts/check_package.sh [PYTHON]   (PYTHON builds; default .venv/bin/python)
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${1:-.venv/bin/python}
BASE_PYTHON=${BASE_PYTHON:-python3}
work=$(mktemp -d "${TMPDIR:-/tmp}/geodesic-transfer-package.XXXXXX")
trap 'rm -rf "$work"' EXIT
started=$(date +%s)
"$PYTHON" -m build --no-isolation --outdir "$work/dist" . >"$work/build.log" 2>&1 || {
  cat "$work/build.log" >&2
  echo "package: the build failed" >&2
  exit 1
}
wheel=$(ls "$work"/dist/*.whl)
sdist=$(ls "$work"/dist/*.tar.gz)
"$PYTHON" -m zipfile -l "$wheel" >"$work/wheel.txt"
tar tzf "$sdist" >"$work/sdist.txt"
grep -q "geodesic_transfer/resources/configs/table.yaml" "$work/sdist.txt" || {
  echo "package: the sdist lacks the shipped configs" >&2
  exit 1
}
for shipped in resources/configs/table.yaml resources/configs/transfer.yaml resources/data/synthetic_reach.xml \
  resources/data/armar6_collision.json py.typed; do
  grep -q "geodesic_transfer/$shipped" "$work/wheel.txt" || {
    echo "package: the wheel lacks geodesic_transfer/$shipped" >&2
    exit 1
  }
done
"$BASE_PYTHON" -m venv "$work/venv"
"$work/venv/bin/python" -m pip install --quiet "torch==2.13.0"
"$work/venv/bin/python" -m pip install --quiet "$wheel"
recordings=${GEODESIC_TRANSFER_DATA:-$(pwd)/../shared/data}
mkdir "$work/run"
cd "$work/run"
unset GEODESIC_TRANSFER_DATA PYTHONPATH
"$work/venv/bin/geodesic-transfer" --version
"$work/venv/bin/geodesic-transfer" -q demo --out demo
"$work/venv/bin/geodesic-transfer" -q transfer synthetic_reach.xml --out transfer --no-record
test -f demo/report.md && test -f transfer/scores.json
if [ -d "$recordings/kit" ]; then
  "$work/venv/bin/geodesic-transfer" -q reproduce --no-ablation --no-record --data-dir "$recordings" --out reproduce
  "$work/venv/bin/geodesic-transfer" -q experiment post --no-record --out post
  test -f reproduce/report.md && test -f post/scores.json
  echo "package: the installed wheel ran every shipped experiment"
else
  echo "package: no KIT recordings at $recordings; the motion experiments were not run from the wheel"
fi
echo "package: wheel and sdist built, the installed wheel ran demo and transfer in $(($(date +%s) - started)) s"
