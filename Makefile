# quadgen — the two commands: `make generate` and `make test`. Each sets up .venv when missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# Reinstalled whenever the project's dependencies change; the extensions are compiled by
# `quadgen build` alone (the `extension` target, which generate, test and bench run), once.
STAMP  := $(VENV)/.quadgen-installed

.PHONY: generate extension check test test-all asan-test bench clean

# The references extra (tests/peers.py's two peers' models), installed for test-all (so CI); a venv without it skips those tests.
REFERENCES := $(VENV)/.quadgen-references-installed

$(STAMP): pyproject.toml setup.py
	@test -x $(BIN)/python || { echo "creating $(VENV) with $(PYTHON)"; $(PYTHON) -m venv $(VENV); }
	@echo "installing quadgen and its dependencies into $(VENV) (pip: half a minute with the packages already downloaded)"
	$(BIN)/python -m pip install --disable-pip-version-check --progress-bar on -e '.[dev]'
	@touch $@

$(REFERENCES): $(STAMP)
	$(BIN)/python -m pip install --disable-pip-version-check --progress-bar on -e '.[dev,references]'
	@touch $@

generate: $(STAMP)
	$(BIN)/quadgen generate
	$(BIN)/quadgen build

# The extensions quadgen._ext_<model>, compiled in place from generated/ (each skipped when up to date).
extension: $(STAMP)
	$(BIN)/quadgen build

check: $(STAMP)
	$(BIN)/quadgen check

# The fast tier; test-all: every test (the slow ones too, and the peers' models of the references extra) and the sanitizer tests.
test: $(STAMP) extension
	$(BIN)/python -m pytest

test-all: $(STAMP) $(REFERENCES) extension
	QUADGEN_HYPOTHESIS=all $(BIN)/python -m pytest -m 'slow or not slow'
	$(MAKE) asan-test

# The extensions (one per model, compiled side by side) built with AddressSanitizer into build/asan (a copy of the
# package beside them) from setup.py's lists of sources, and the fuzz test and the runtime, fork,
# out-overlap, Ctrl-C, closed-loop, JAX kernel (XLA calling them), argument-rule and oracle tests run against them with
# libasan preloaded. QUADGEN_FUZZ_EXAMPLES sets the fuzz test's size.
ASAN_DIR := build/asan
asan-test: $(STAMP)
	rm -rf $(ASAN_DIR) && mkdir -p $(ASAN_DIR)
	cp -r src/quadgen $(ASAN_DIR)/quadgen && rm -f $(ASAN_DIR)/quadgen/_ext*.so
	cp -r generated/metadata $(ASAN_DIR)/quadgen/_metadata && cp -r generated/numpy $(ASAN_DIR)/quadgen/_numpy && cp -r generated/casadi $(ASAN_DIR)/quadgen/_casadi \
	    && cp -r generated/jax $(ASAN_DIR)/quadgen/_jax
	pids=; for model in $$($(BIN)/python -c 'import setup; print(*setup.MODELS)'); do \
	    gcc -std=c99 -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined -DQG_BASELINE_ONLY \
	        -shared -fPIC -pthread $$($(BIN)/python -c 'import sysconfig, numpy, setup; print(*("-I" + d for d in setup.EXTENSION_INCLUDE_DIRS), *("-D%s=%s" % m for m in setup.EXTENSION_MACROS), "-I" + sysconfig.get_paths()["include"], "-I" + numpy.get_include())') \
	        $$($(BIN)/python -c "import setup; print(*setup.extension_sources('$$model'))") -lm \
	        -o $(ASAN_DIR)/quadgen/_ext_$$model$$($(BIN)/python -c 'import sysconfig; print(sysconfig.get_config_var("EXT_SUFFIX"))') & \
	    pids="$$pids $$!"; \
	done; for pid in $$pids; do wait $$pid || exit 1; done
	LD_PRELOAD="$$(gcc -print-file-name=libasan.so) $$(gcc -print-file-name=libubsan.so)" ASAN_OPTIONS=detect_leaks=0:allocator_may_return_null=1 \
	    QUADGEN_ASAN=1 QUADGEN_FUZZ_EXAMPLES=$${QUADGEN_FUZZ_EXAMPLES:-3000} PYTHONPATH=$(ASAN_DIR):. \
	    $(BIN)/python -m pytest -p no:cacheprovider -m 'slow or not slow' tests/test_fuzz.py tests/test_runtime.py tests/test_bad_input.py \
	        tests/test_fork.py tests/test_out_overlap.py tests/test_interrupt.py tests/test_airframe_models.py \
	        tests/test_closed_loop.py tests/test_jax_kernels.py tests/test_runtime_rules.py tests/test_oracles.py

# The benchmark (bench/run.py): Markdown tables of ns per state, every competitor side by side,
# written to docs/bench.md (the README quotes its figures: tests/test_docs.py holds them to it);
# BENCH_ARGS="--previous OLD/quadgen/_ext_plus*.so" times the plus model against an earlier build too.
bench: $(STAMP) extension
	$(BIN)/python bench/run.py --out docs/bench.md $(BENCH_ARGS)

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .hypothesis

# The vendored three.js bundle (templates/explorer/vendor/), rebuilt from the npm registry with the
# versions pinned in web/package-lock.json. Needs the network; `make generate` only copies the result.
.PHONY: three-bundle explorer-bundle
three-bundle:
	cd web && npm ci --no-audit --no-fund && npm run bundle

# The explorer's application (templates/explorer/static/explorer.js), bundled by esbuild from its
# modules in templates/explorer/src/ (web/bundle-explorer.mjs; esbuild pinned in web/package-lock.json).
# Run after editing the modules; `make generate` only copies the result.
explorer-bundle:
	cd web && { test -x node_modules/.bin/esbuild || npm ci --no-audit --no-fund; } && npm run explorer

# The explorer's screenshots in docs/ (web/screenshots.py: the generated page in /usr/bin/chromium
# after one scripted flight), committed; run after changing what the page shows.
.PHONY: screenshots
screenshots: $(STAMP)
	$(BIN)/python web/screenshots.py
