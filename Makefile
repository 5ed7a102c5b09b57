# slsim: two commands do all the set-up (README "Quick start").
#   make demo   create .venv, install what is missing, run the main job
#   make test   the same set-up, then the test suite
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.slsim-installed
PYTHON ?= python3

.PHONY: setup llvm demo test test-quick docs bench spectra clean

setup: llvm $(STAMP)

# Mitsuba's LLVM variants need libLLVM 19 (Debian's 15/16 abort at render
# time). Install it when missing and we are root; otherwise warn: slsim then
# falls back to the slow scalar_spectral variant.
llvm:
	@if ldconfig -p 2>/dev/null | grep -q 'libLLVM\(-19\|\.so\.19\)'; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing libllvm19 for Mitsuba's LLVM variants"; \
	  apt-get install -y -qq libllvm19 >/dev/null 2>&1 || \
	  { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq libllvm19 >/dev/null 2>&1; } || \
	  echo "warning: could not install libllvm19; slsim will render with scalar_spectral (slow)"; \
	else echo "warning: libLLVM 19 not found (install libllvm19 as root); slsim will render with scalar_spectral (slow)"; fi

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet --disable-pip-version-check --upgrade pip
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[test]'
	@touch $@

demo: setup
	$(VENV)/bin/slsim design scenes/bumper_night_1p2m.yaml
	@# fig13 resumes an interrupted demo, but refuses a set made by other code
	@# or scenes: when any changed since out/demo began, begin it afresh.
	@if [ ! -e out/.demo-inputs ] || [ -n "$$(find slsim scenes spectra -type f -newer out/.demo-inputs -not -name "*.pyc" -print -quit)" ]; then \
		rm -rf out/demo; mkdir -p out; touch out/.demo-inputs; fi
	$(VENV)/bin/slsim fig13 -o out/demo --frames 24

test: setup
	$(PY) -m pytest -q

# The development loop: the suite without the slow, rendering-heavy tests.
test-quick: setup
	$(PY) -m pytest -q -m "not slow and not render"

# The documentation site (site/), strict: a broken link, a missing page or
# reference, or a docstring the API pages cannot parse fails the build. The
# notebook pages are the notebooks run at their small size
# (SLSIM_NOTEBOOK_SMALL=1) in build/docs/notebooks/ (docs/hooks/notebooks.py):
# a cell that raises fails it too.
DOCS_STAMP := $(VENV)/.slsim-docs-installed
$(DOCS_STAMP): pyproject.toml | $(STAMP)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[test,docs]'
	@touch $@

docs: setup $(DOCS_STAMP)
	@echo "docs: running the notebooks (small) and building the site, a few minutes"
	SLSIM_NOTEBOOK_SMALL=1 NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --quiet
	@echo "docs: site/index.html"

bench: setup
	$(PY) -m benchmarks

# Regenerate the modelled curves in spectra/ (the tests check they match).
spectra: setup
	$(PY) -m slsim.spectral.modelled spectra

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info site .cache
