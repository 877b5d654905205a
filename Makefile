# `make test` and `make demo` each create (or reuse) .venv and install what they need.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.ltlcert-installed
PIP := $(PY) -m pip install --disable-pip-version-check -q
# Where torch comes from: empty = pip's configured index (on the project's machines it
# serves the CPU wheel); elsewhere `make test TORCH_INDEX=https://download.pytorch.org/whl/cpu`,
# since plain PyPI's Linux wheel of torch is the CUDA build.
TORCH_INDEX ?=

.PHONY: test demo bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	# torch first, pinned: a bare `torch` requirement would pull a multi-GB CUDA build.
	$(PIP) torch==2.13.0 $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX))
	$(PIP) -e '.[test]'
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q -n 2

demo: $(STAMP)
	# Example 1's annotated LDBA; the committed policies simulated again (checked against
	# their committed records: Table 1 and Figure 1); then the whole pipeline on a reduced budget.
	$(VENV)/bin/ltlcert translate "F(a & F b)" --annotate --exclusive-ap a,b --format text
	$(VENV)/bin/ltlcert demo
	$(VENV)/bin/ltlcert reproduce --quick

bench: $(STAMP)
	$(PIP) -e '.[bench]'
	for b in benchmarks/*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info
