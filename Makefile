# ensemble-racer: build, serve, test and package.
#
#   make serve [PORT=8080]   install what is missing, build the wasm (release), serve www/
#   make test                the same setup plus Chromium, then cargo test, wasm tests on node, e2e
#   make package             the npm package in pkg/, fields shaped by pkg-config/
#   make bench | bench-wasm | bench-browser | bench-laps | bench-load | bench-python | bench-table | bench-reference | profile | test-set | tuning | fmt | lint
#   make sb3-compare         optional, not in `make test`: Stable-Baselines3's TD3 against ours
#
# Every install step checks what is already there (exact versions where a version matters) and
# does nothing when it is, so a re-run goes straight to building and testing.

SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c
.DEFAULT_GOAL := help

# Tools installed by cargo and npm live here; recipes must find them even when the caller's PATH
# does not (CI, a fresh shell).
export PATH := $(HOME)/.cargo/bin:$(CURDIR)/node_modules/.bin:$(PATH)
export DEBIAN_FRONTEND := noninteractive

PORT ?= 8080
WASM_TARGET := wasm32-unknown-unknown
# wasm-pack's own version does not have to match anything; pinned so every machine builds alike.
WASM_PACK_VERSION := 0.15.1
# wasm-bindgen-cli must be exactly the wasm-bindgen the crate links, or the generated glue breaks:
# read it from Cargo.lock rather than repeating it here.
WASM_BINDGEN_VERSION := $(shell awk '/^name = "wasm-bindgen"$$/ { getline; gsub(/"/, "", $$3); print $$3 }' Cargo.lock)
SUDO := $(if $(filter 0,$(shell id -u)),,sudo)

WASM_OUT := www/pkg
WASM_BUILT := $(WASM_OUT)/ensemble_racer_bg.wasm
RUST_SOURCES := $(shell find src -name '*.rs') Cargo.toml Cargo.lock
NPM_STAMP := node_modules/.installed-from-lock

.PHONY: help serve test package bench fmt lint setup setup-rust setup-wasm-pack setup-wasm-bindgen \
        setup-npm setup-chromium wasm bench-wasm bench-browser bench-laps bench-load test-native test-wasm-node test-e2e \
        test-package setup-python test-python bench-python bench-table setup-sb3 sb3-compare race-cache test-set check-results rliable-check tuning bench-reference profile

help:
	@sed -n '3,7p' Makefile | sed 's/^# \{0,1\}//'

# ---------------------------------------------------------------------------------------------
# Installs: each one a cheap check first.

setup: setup-rust setup-wasm-pack setup-wasm-bindgen setup-npm

setup-rust:
	@rustup target list --installed | grep -qx '$(WASM_TARGET)' \
	  || { echo '==> rustup target add $(WASM_TARGET)'; rustup target add $(WASM_TARGET); }

setup-wasm-pack:
	@if [ "$$(wasm-pack --version 2>/dev/null)" != 'wasm-pack $(WASM_PACK_VERSION)' ]; then \
	  echo '==> cargo install wasm-pack $(WASM_PACK_VERSION) (about 2 min)'; \
	  cargo install wasm-pack --version '$(WASM_PACK_VERSION)'; \
	fi

# wasm-pack would download wasm-bindgen itself, which cannot work here; with the right version on
# PATH it uses that one. The same package brings wasm-bindgen-test-runner for the wasm tests.
setup-wasm-bindgen:
	@test -n '$(WASM_BINDGEN_VERSION)' || { echo 'wasm-bindgen not found in Cargo.lock' >&2; exit 1; }
	@if [ "$$(wasm-bindgen --version 2>/dev/null)" != 'wasm-bindgen $(WASM_BINDGEN_VERSION)' ]; then \
	  echo '==> cargo install wasm-bindgen-cli $(WASM_BINDGEN_VERSION) (about 5 min)'; \
	  cargo install wasm-bindgen-cli --version '$(WASM_BINDGEN_VERSION)' --force; \
	fi

# binaryen gives wasm-opt (wasm-pack runs it on release builds); playwright-core drives Chromium.
setup-npm: $(NPM_STAMP)
$(NPM_STAMP): package.json package-lock.json
	@echo '==> npm ci'
	npm ci --no-audit --no-fund
	@touch $@

# Debian's Chromium: playwright's own browser download does not work on these machines.
setup-chromium:
	@test -x /usr/bin/chromium || { \
	  echo '==> apt-get install chromium'; \
	  $(SUDO) apt-get update && $(SUDO) apt-get install -y chromium; }

# ---------------------------------------------------------------------------------------------
# Build and serve.

wasm: $(WASM_BUILT)
$(WASM_BUILT): $(RUST_SOURCES) | setup
	wasm-pack build --target web --release --out-dir $(WASM_OUT) --no-pack
	@touch $@

# http.server on Python >= 3.10 already sends .wasm as application/wasm and .js as
# text/javascript, which WebAssembly.instantiateStreaming and ES modules need.
serve: wasm
	@echo '==> http://127.0.0.1:$(PORT)/'
	python3 -m http.server '$(PORT)' --bind 127.0.0.1 --directory www

# ---------------------------------------------------------------------------------------------
# Tests: native (test profile, no lto), wasm on node, then the page in headless Chromium.

test: setup setup-chromium test-native test-wasm-node test-e2e test-package test-python

test-native:
	cargo test

# The wasm suites are the library's own wasm tests (`--lib`: the pinned frame) and the tests/*.rs
# files that are wasm32-only as a whole (`#![cfg(target_arch = "wasm32")]`), run on node by
# wasm-bindgen-test-runner. The native-only suites are not built for wasm32.
WASM_NODE_TESTS := $(basename $(notdir $(shell grep -l '^\#!\[cfg(target_arch = "wasm32")\]' tests/*.rs)))

test-wasm-node: setup
	@test -n '$(WASM_NODE_TESTS)' || { echo 'no wasm32-only test files in tests/' >&2; exit 1; }
	CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner WASM_BINDGEN_TEST_ONLY_NODE=1 \
	  cargo test --target $(WASM_TARGET) --lib $(addprefix --test ,$(WASM_NODE_TESTS))

test-e2e: wasm setup-chromium
	node --test tests/e2e/

# Optional, not part of `make test` (which runs 20 rounds): tests/run_cache.rs's race of two
# writers of one table5 job on one --out, as threads and as two `racer table5 --job` processes,
# for 100 rounds each; every round must leave one whole run (record and agent agree).
race-cache:
	RACE_CACHE_ROUNDS=100 cargo test --test run_cache two_ -- --nocapture

# ---------------------------------------------------------------------------------------------
# Package: pkg/ as wasm-pack emits it, then the fields pkg-config/ owns merged into package.json.

package: wasm
	node pkg-config/shape.mjs pkg

# The package as a teacher installs it: npm pack, installed into fresh projects built by Vite,
# webpack and Rollup, loaded in Chromium; the facade imported in Node.
test-package: package setup-npm setup-chromium
	node --test tests/package/

bench:
	cargo run --release --bin racer -- bench env --json
	cargo run --release --bin racer -- bench learn --json

# The same numbers inside wasm on node (a release build for the nodejs target in target/).
bench-wasm: setup
	wasm-pack build --target nodejs --release --out-dir target/pkg-node --no-pack
	@# The nodejs glue is CommonJS; without this the repo's "type": "module" would apply to it.
	echo '{"type": "commonjs"}' > target/pkg-node/package.json
	node tests/bench/wasm.mjs target/pkg-node 3

# The README's performance table: native, node and Chromium in turn, medians of 3 rounds; the
# rounds, the machine and the table go to docs/bench/bench-table.json (the README's source).
bench-table: setup setup-npm setup-chromium wasm
	cargo build --release --bin racer
	wasm-pack build --target nodejs --release --out-dir target/pkg-node --no-pack
	echo '{"type": "commonjs"}' > target/pkg-node/package.json
	node tests/bench/table.mjs target/release/racer target/pkg-node 3 3 docs/bench/bench-table.json

# The published numbers recomputed from the committed data (part of `make test` too, as a cargo
# test): table5.md from docs/runs/, and what README.md and docs/results.md quote of it and of
# docs/bench/test-set/. No training; a few seconds once built.
check-results:
	cargo test --test check_results

# The plan of the published Table V: ten training seeds for the paper's sensor-net rows and the
# laps recipe, five for the CNN baseline and the other rows of ours.
TABLE5_PLAN := --seeds 10 --extension-seeds 5 --row-seeds cnn=5,laps=10 \
  --methods cnn,sensor,bootstrap,multistage,ensemble,ensemble-td3,ensemble-learned,ensemble-td3-lookahead,laps

# The published numbers on the test set (agent::TEST_SET, 100 tracks no development touched):
# every cached Table V agent evaluated again (docs/table5-test-set.md), and the laps recipe's
# ten agents evaluated as gym does (docs/bench/test-set/). No training; about a minute.
test-set:
	cargo build --release --bin racer
	target/release/racer table5 $(TABLE5_PLAN) --report-only --test-set --out docs
	mkdir -p docs/bench/test-set
	for s in 0 1 2 3 4 5 6 7 8 9; do \
	  target/release/racer eval --agent docs/runs/laps-seed$$s.agent.json \
	    --test-set --no-grass-termination --json > docs/bench/test-set/laps-seed$$s.json; \
	done

# The evidence of docs/tuning.md, rerun: one training run per configuration ("name|method|
# episodes|training seed|evaluation tracks|config"), evaluated on the first development tracks;
# the evaluations go to docs/bench/tuning/ (checked by `make check-results`). About 15 minutes on
# one core.
TUNING_RUNS := 'lillicrap-tau|sensor|400|1|50|{"policy":{"net":{"tau":0.001}}}' \
  'default|sensor|400|1|50|{}' \
  'two-updates|sensor|400|1|50|{"updates_per_step":2}' \
  'f1-angle-difference|sensor|400|1|50|{"stages":{"f1":{"angle_term":"AngleDifference"}}}' \
  'cnn-no-penalty|cnn|60|0|100|{"pixels":{"pre_tanh_l2":0}}'

tuning:
	cargo build --release --bin racer
	mkdir -p target/tuning docs/bench/tuning
	for run in $(TUNING_RUNS); do \
	  IFS='|' read -r name method episodes seed tracks config <<< "$$run"; \
	  echo "$$config" > target/tuning/$$name.config.json; \
	  target/release/racer train --method $$method --episodes $$episodes --seed $$seed \
	    --config target/tuning/$$name.config.json --out target/tuning/$$name.agent.json && \
	  target/release/racer eval --agent target/tuning/$$name.agent.json --episodes $$tracks --seed 0 \
	    --json > docs/bench/tuning/$$name.json || exit 1; \
	done

# What the page's first load transfers, request by request, as served and gzipped (until it
# watches its pretrained agent); the totals and the machine go to docs/bench/load.json.
bench-load: wasm setup-npm setup-chromium
	node tests/bench/load.mjs docs/bench/load.json

# The learner's numbers inside wasm in headless Chromium: the playground's own build (www/pkg)
# on a page's main thread.
bench-browser: wasm setup-npm setup-chromium
	node tests/bench/browser.mjs 4
	node tests/bench/workers.mjs 20 sensor docs/bench/workers.json

# The playground's defaults as a person meets them: Train for 5 minutes in Chromium, then
# Evaluate the agent trained here on 100 tracks; one JSON line (laps completed, gym score, rates).
bench-laps: wasm setup-npm setup-chromium
	node tests/bench/laps.mjs 5 0 "" docs/bench/page-laps-5min.json

# ---------------------------------------------------------------------------------------------
# Python: the Gymnasium binding (python/), built by maturin into a virtual environment.

VENV := .venv
PY_STAMP := $(VENV)/.installed-$(shell cksum python/pyproject.toml | cut -d' ' -f1)

setup-python: $(PY_STAMP)
$(PY_STAMP): python/pyproject.toml
	@echo '==> python virtual environment in $(VENV)'
	python3 -m venv $(VENV) || { $(SUDO) apt-get install -y python3-venv && python3 -m venv $(VENV); }
	$(VENV)/bin/pip install --quiet --disable-pip-version-check 'maturin>=1.5,<2' 'gymnasium>=1.0,<2' numpy pytest
	@touch $@

# The binding (a debug build is enough for the tests), then its pytest suite; the suite compares
# tracks with the racer binary `cargo test` built.
test-python: setup-python
	cd python && VIRTUAL_ENV=$(CURDIR)/$(VENV) PATH=$(CURDIR)/$(VENV)/bin:$$PATH maturin develop --quiet
	test -x target/debug/racer || cargo build --bin racer
	$(VENV)/bin/python -m pytest -q python/tests

# Steps per second from Python against gymnasium's own CarRacing-v3 (Box2D), one run, written to
# docs/bench/bench-python.json (the README's source).
bench-python: setup-python
	$(VENV)/bin/pip install --quiet --disable-pip-version-check 'gymnasium[box2d]>=1.0,<2'
	cd python && VIRTUAL_ENV=$(CURDIR)/$(VENV) PATH=$(CURDIR)/$(VENV)/bin:$$PATH maturin develop --release --quiet
	$(VENV)/bin/python python/bench.py 5 docs/bench/bench-python.json

# The learner against PyTorch on the same nets and the env against gymnasium's CarRacing-v3, one
# thread, in one run (python/bench_reference.py), written to docs/bench/reference.json. Uses the
# Stable-Baselines3 environment for torch (several GB the first time: `make setup-sb3`).
# Where each learner's update goes (spans timed by the CPU's time-stamp counter; a separate build
# with the profile feature, in its own target directory).
profile:
	cargo build --release --features profile --target-dir target/profile --bin racer
	target/profile/release/racer bench profile --seconds 20 --json > docs/bench/profile.json

bench-reference: setup-sb3
	$(SB3_VENV)/bin/pip install --quiet --disable-pip-version-check 'gymnasium[box2d]>=1.0,<2'
	cargo build --release --bin racer
	$(SB3_VENV)/bin/python python/bench_reference.py 3 3 docs/bench/reference.json

# ---------------------------------------------------------------------------------------------
# Optional, not part of `make test`: the statistics of docs/table5.md recomputed by the
# `rliable` package on the committed runs (python/rliable_check.py, about 15 min on one core:
# arch's stratified bootstrap is slow); writes docs/bench/rliable-check.json.
RLIABLE_VENV := target/rliable/venv
RLIABLE_STAMP := $(RLIABLE_VENV)/.installed-$(shell cksum python/requirements-rliable.txt | cut -d' ' -f1)

rliable-check: $(RLIABLE_STAMP)
	$(RLIABLE_VENV)/bin/python python/rliable_check.py

$(RLIABLE_STAMP): python/requirements-rliable.txt
	python3 -m venv $(RLIABLE_VENV) || { $(SUDO) apt-get install -y python3-venv && python3 -m venv $(RLIABLE_VENV); }
	$(RLIABLE_VENV)/bin/pip install --quiet --disable-pip-version-check -r python/requirements-rliable.txt
	@touch $@

# Optional, not part of `make test`: Stable-Baselines3's TD3 (RL-Baselines3-Zoo's published
# LunarLanderContinuous hyper-parameters, our nets' sizes) against our TD3 on the same env ticks,
# both evaluated on the test set (docs/results.md). SB3 gets its own virtual environment, pinned
# by python/requirements-sb3.txt (torch from PyPI brings several GB of CUDA wheels). For each
# seed in SB3_SEEDS: our run (SB3_EPISODES episodes), its evaluation, then SB3's run for the env
# ticks ours took and its evaluation; one process at a time, each on one core at nice 19. The
# committed outputs go to docs/bench/sb3/seedS/; the agent files (ours about 650 kB, SB3's zip) to
# target/sb3/seedS/, not committed. Last, the script's evaluation of our first seed's agent, to set
# beside racer eval's.

SB3_VENV := target/sb3/venv
SB3_STAMP := $(SB3_VENV)/.installed-$(shell cksum python/requirements-sb3.txt | cut -d' ' -f1)
SB3_SEEDS ?= 0 1 2 3 4
SB3_EPISODES ?= 400
SB3_DOCS := docs/bench/sb3

setup-sb3: $(SB3_STAMP)
$(SB3_STAMP): python/requirements-sb3.txt
	@echo '==> python virtual environment in $(SB3_VENV) (stable-baselines3, torch)'
	python3 -m venv $(SB3_VENV) || { $(SUDO) apt-get install -y python3-venv && python3 -m venv $(SB3_VENV); }
	$(SB3_VENV)/bin/pip install --quiet --disable-pip-version-check -r python/requirements-sb3.txt
	@touch $@

# /usr/bin/time (Debian's `time`) records each of our runs' wall and CPU time in ours.time.json.
sb3-compare: setup-sb3
	@command -v /usr/bin/time >/dev/null || $(SUDO) apt-get install -y time
	cd python && VIRTUAL_ENV=$(CURDIR)/$(SB3_VENV) PATH=$(CURDIR)/$(SB3_VENV)/bin:$$PATH maturin develop --release --quiet
	cargo build --release --bin racer
	for s in $(SB3_SEEDS); do \
	  d=$(SB3_DOCS)/seed$$s; w=target/sb3/seed$$s; mkdir -p $$d $$w; \
	  /usr/bin/time -o $$d/ours.time.json -f '{"wall_time_s": %e, "user_s": %U, "sys_s": %S}' \
	    nice -n 19 target/release/racer train --method laps --progress-lap 0 --episodes $(SB3_EPISODES) \
	    --seed $$s --out $$w/ours.agent.json --log $$d/ours.log.jsonl; \
	  nice -n 19 target/release/racer eval --agent $$w/ours.agent.json --test-set \
	    --no-grass-termination --json > $$d/ours.eval.json; \
	  nice -n 19 $(SB3_VENV)/bin/python python/sb3_td3.py --same-budget-as $$d/ours.log.jsonl \
	    --seed $$s --out $$d --save-model $$w/td3.zip --json > /dev/null; \
	done
	nice -n 19 $(SB3_VENV)/bin/python python/sb3_td3.py --agent target/sb3/seed$(firstword $(SB3_SEEDS))/ours.agent.json \
	  --json > $(SB3_DOCS)/script-eval-seed$(firstword $(SB3_SEEDS)).json

fmt:
	cargo fmt --all -- --check

# Also: no function over 120 lines in www/*.js or src/ outside test code (tools/function-length.mjs).
lint: fmt
	cargo clippy --all-targets -- -D warnings
	node tools/function-length.mjs
