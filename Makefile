# One venv, one set-up, two entry points: `make demo` (the main job) and `make test` (all tests).
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test bench clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# torch==2.13.0 is the CPU wheel on this disk; asking for it first keeps pip off CUDA builds.
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[vision,pepper,plot,web,dev]'
	# the default feature network exported for ONNX Runtime once, into the compiled-network cache
	# (perception/compiled.py), so that the first `normbot run` asks its first question at once
	$(BIN)/python -c "from perception.extractors import make_extractor; make_extractor()"
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/normbot demo

# .ci/system-deps: chromium, chromium-driver and espeak-ng through apt-get when missing (root or
# sudo without a password), else one line says what to run; the browser and speech tests need them.
# PYTHONDONTWRITEBYTECODE emptied: the hundreds of normbot processes the tests start read the
# project's compiled modules (and pytest its rewritten test modules) instead of compiling them
# again each time, where the environment turns bytecode off (these machines do); __pycache__ is
# ignored by git.
test: $(STAMP)
	.ci/system-deps
	.ci/axe-core
	PYTHONDONTWRITEBYTECODE= $(BIN)/python -m pytest -q -n 2 --dist worksteal

clean:
	rm -rf $(VENV) build *.egg-info
