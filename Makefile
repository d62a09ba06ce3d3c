# The project's single entry point. `make main` and `make test` work on a fresh machine
# with only a Rust toolchain and Python >= 3.10 with pip: they create .venv and install into it.

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
OUT    ?= reproduce

.PHONY: main study test install lint lint-rust lint-python docs rust-test py-test py-test-fast fuzz wheel-smoke reproduce bench clean

# Packages are installed with uv: its cache is hard-linked into both venvs (.venv and the
# wheel's), so PyTorch's several GB sit on disk once, and it fetches in parallel.
UV     := $(VENV)/bin/uv

$(PY):
	$(PYTHON) -m venv $(VENV)

$(UV): | $(PY)
	$(PY) -m pip install -q --upgrade pip uv

STAMP  := $(VENV)/.installed

# The first line of each long stage: its name and the clock, so a log shows where the time went.
STAGE   = @echo "== $@ at $$(date +%T)"

# Builds the Rust extension (release) and installs vl-gym with its test extras (the docs' included), editable;
# again only when the Rust sources or the package metadata change. Bytecode is compiled at
# install (uv does not by default): where PYTHONDONTWRITEBYTECODE is set, every process would
# otherwise compile the modules it imports (PyTorch's thousands) afresh.
$(STAMP): $(UV) pyproject.toml Cargo.toml $(shell find src -name '*.rs') $(wildcard configs/scenarios/*.toml)
	$(STAGE)
	$(UV) pip install --python $(PY) --compile-bytecode -e ".[test]"
	touch $@

install: $(STAMP)

RUN    ?= dagger_gallery
TRAIN  ?= configs/train/dagger_gallery.toml

# The main job: train a policy on the default config, then evaluate it against the
# analytic planners; the report is runs/$(RUN)/report.md.
main: install
	$(VENV)/bin/vl-gym train --config $(TRAIN) --name $(RUN)
	$(VENV)/bin/vl-gym evaluate --model runs/$(RUN)/model.zip
	@echo "report: runs/$(RUN)/report.md"

# The multi-seed study: the default run trained and evaluated with three seeds on Ray Tune;
# each seed and their mean in runs/study/results.md (ADDRESS=host:port joins a running cluster).
study: install
	$(VENV)/bin/vl-gym sweep --config configs/train/study.toml $(if $(ADDRESS),--address $(ADDRESS))

# The paper's five simulations: figures and summary.md in $(OUT)/.
reproduce: install
	$(VENV)/bin/vl-gym reproduce --out $(OUT)

# Formatting, lints (no module uses another's private names: tools/check_private_names.py) and
# the extension's type stub against the built module. The Python half (the stub check: mypy,
# half a minute on one core) runs beside clippy's build.
lint: install
	$(STAGE)
	$(MAKE) --no-print-directory -j2 lint-rust lint-python

lint-rust:
	cargo fmt --check
	cargo clippy --all-targets --features python -- -D warnings

lint-python: install
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) tools/check_private_names.py
	$(PY) -m mypy.stubtest vl_gym._core

# The docs site (mkdocs.yml, docs/) into site/: the interface, config-key and command pages are
# generated from the package at build time (docs/gen_pages.py); any warning is an error.
docs: install
	$(STAGE)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --site-dir site
	@echo "docs: site/index.html"

# The recording and the lane tests again with the baseline build of the simulator steps (AVX2
# off), so both builds run here.
rust-test:
	$(STAGE)
	cargo test
	VL_GYM_NO_AVX2=1 cargo test --lib lanes
	VL_GYM_NO_AVX2=1 cargo test --test bit_identity

# Tests share the cores (pytest-xdist): one worker per core.
py-test: install
	$(STAGE)
	$(PY) -m pytest -q -n auto --dist loadgroup

# The Python suite without the slow tests (PPO, Ray, rl-zoo3), for a quick check.
py-test-fast: install
	$(PY) -m pytest -q -n auto --dist loadgroup -m "not slow"

# Property tests for longer: fresh cases of tests/properties.rs for FUZZ_SECONDS on a thread
# per core (the case counts are printed: 40 s on two cores drew more than 60 s on one did),
# then tests/python/test_properties.py with FUZZ_EXAMPLES examples each.
FUZZ_SECONDS  ?= 40
FUZZ_EXAMPLES ?= 400
fuzz: install
	$(STAGE)
	VL_GYM_FUZZ_SECONDS=$(FUZZ_SECONDS) cargo test --test properties -- --ignored --nocapture
	VL_GYM_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(PY) -m pytest -q -n auto -p no:cacheprovider tests/python/test_properties.py

# The package as a user installs it: the abi3 wheel (maturin build --release) into a clean venv
# with the training extra, then tests/wheel_smoke.py from outside the source tree, against the
# seeded episode of the source build.
WHEELS     := target/wheels
WHEEL_VENV := .venv-wheel
wheel-smoke: install
	$(STAGE)
	rm -rf $(WHEELS) $(WHEEL_VENV)
	$(VENV)/bin/maturin build --release --out $(WHEELS)
	$(PYTHON) -m venv $(WHEEL_VENV)
	$(UV) pip install -q --python $(WHEEL_VENV)/bin/python "$$(ls $(WHEELS)/vl_gym-*.whl)[train]"
	$(PY) tests/wheel_smoke.py --record $(WHEELS)/episode.npz
	cd $(WHEELS) && $(CURDIR)/$(WHEEL_VENV)/bin/python $(CURDIR)/tests/wheel_smoke.py --compare episode.npz

# The whole test suite: checks, the docs, Rust (no Python needed), Python, a bounded fuzz run, then the wheel.
test: lint docs rust-test py-test fuzz wheel-smoke
	$(STAGE)

# Throughput: Rust core rows, then the native vector env against SyncVectorEnv.
bench: install
	cargo bench --bench core
	$(PY) benches/compare.py

clean:
	rm -rf $(VENV) $(WHEEL_VENV) target site $(OUT)
