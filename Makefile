# hierrel: `make demo` sets up and runs the main job; `make test` sets up and runs
# every test. Both bootstrap what they need (the .venv with torch/bpy, the Rust
# build) and are idempotent; a second run needs no network.

VENV := $(CURDIR)/.venv
PY := $(VENV)/bin/python
BIN := target/release/hierrel
export LIBTORCH_USE_PYTORCH := 1
export PATH := $(VENV)/bin:$(PATH)
CARGO ?= cargo

.PHONY: setup build py-install wheel addon demo test lint rust-test py-test bench clean-out

setup:
	@bash scripts/bootstrap.sh

build: setup
	$(CARGO) build --release -p hierrel-cli

# The Python package (pyo3 + maturin), installed into .venv.
py-install: setup
	VIRTUAL_ENV=$(VENV) $(VENV)/bin/maturin develop --release -q -m rust/hierrel-py/Cargo.toml

# The one installable package: dist/hierrel-*.whl (Python API + engine + models + backbone).
wheel: build
	bash scripts/build_wheel.sh dist

# The Blender extension zip (with engine.py and the request schema): dist/hierrel-*.zip.
addon: setup
	$(PY) scripts/build_addon.py --out dist

demo: build
	@bash examples/demo.sh

# Rust: format, clippy with the workspace lints (missing_docs, no unwrap/expect
# outside tests) as errors. Python: ruff, mypy (mypy.ini: package, add-on, tests),
# and stubtest: the extension's stubs (_hierrel.pyi) against the built module.
lint: py-install
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --all-targets -- -D warnings
	PYO3_PYTHON=$(PY) $(CARGO) clippy -p hierrel-py --features extension-module -- -D warnings
	$(PY) -m ruff check
	$(PY) -m mypy
	cd rust/hierrel-py/python && $(PY) -m mypy.stubtest hierrel._hierrel

rust-test: setup
	$(CARGO) test --lib --bins --tests
	# Every fuzz target over its committed seeds and seeded mutations (stable, seconds).
	$(CARGO) test --release --manifest-path fuzz/Cargo.toml --no-default-features

py-test: build py-install
	$(PY) -m pytest -q tests

test: lint rust-test py-test

bench: build
	$(PY) -m pip install --quiet -r bench/requirements.txt
	$(CARGO) bench -p hierrel-data --bench data
	HIERREL_PYTHON=$(PY) $(CARGO) bench -p hierrel-relations --bench triplets

clean-out:
	rm -rf out
