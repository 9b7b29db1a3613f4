# Everything a fresh machine needs, installed into .venv from PyPI.
VENV    := .venv
PY      := $(VENV)/bin/python
SOURCES := pyproject.toml $(shell find pyhost kernels bench -type f -not -path '*/__pycache__/*')

.PHONY: render test lint clean

# A non-editable install, as a user gets it: re-run whenever a source changes.
$(VENV)/.installed: $(SOURCES)
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet ".[test,bench]"
	touch $@

render: $(VENV)/.installed
	mkdir -p out
	$(VENV)/bin/phongcast render scenes/default.toml -o out/default.exr --png out/default.png

test: $(VENV)/.installed
	$(VENV)/bin/ruff check pyhost tests bench
	$(PY) -m pytest -q

clean:
	rm -rf $(VENV) build out
