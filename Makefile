# The project's single entry point. `make main` and `make test` work on a fresh machine
# with only a Rust toolchain and Python >= 3.10 with pip: they create .venv and install into it.

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
OUT    ?= reproduce

.PHONY: main test install rust-test py-test reproduce clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip

# Builds the Rust extension (release) and installs vl-gym with its test extras, editable.
install: $(PY)
	$(PY) -m pip install -e ".[test]"

# The main job: reproduce the paper's simulations into $(OUT)/.
main: install
	$(VENV)/bin/vl-gym reproduce --out $(OUT)

reproduce: main

rust-test:
	cargo test

py-test: install
	$(PY) -m pytest -q

# The whole test suite: Rust (no Python needed) then Python.
test: rust-test py-test

clean:
	rm -rf $(VENV) target $(OUT)
