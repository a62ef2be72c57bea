#!/usr/bin/env bash
# The Python package's tests: a venv beside the cargo target (reused from run to run), the
# pinned test requirements, the wheel built by maturin into the same target folder (so it
# reuses what `cargo test --release` compiled: only pyo3 and the extension crate build),
# installed, and pytest against it and the `svasim` binary of that build.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
python="${PYTHON:-python3}"
venv="$CARGO_TARGET_DIR/python-venv"
if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r python/requirements-test.txt
rm -rf "$CARGO_TARGET_DIR/wheels"
(cd python && "$venv/bin/maturin" build --release --quiet --interpreter "$venv/bin/python" --out "$CARGO_TARGET_DIR/wheels")
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$CARGO_TARGET_DIR"/wheels/svasim-*.whl
# The command line the tests compare with: the release build of this checkout.
cargo build --release --quiet --bin svasim
export SVASIM_BIN="$CARGO_TARGET_DIR/release/svasim"
# Ray's local cluster must not report usage statistics over the network.
export RAY_USAGE_STATS_ENABLED=0
# Run from outside python/ so that `import svasim` is the installed wheel, not the source.
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests "$@"
