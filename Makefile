# Thin wrapper over CMake. `make serve` and `make test` do everything on a fresh Debian 12.
JOBS    ?= $(shell nproc 2>/dev/null || echo 2)
DB      ?= var/roughgas.db
LISTEN  ?= 127.0.0.1:8080
PREFIX  ?= /usr/local

.PHONY: all deps build test test-fast tsan fuzz install serve bench validate clean

all: build

deps:
	@bash scripts/install-deps.sh

build: deps
	@cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
	@cmake --build build -j $(JOBS)

# Sanitizer (ASan+UBSan) build in build/sanitize, then the whole suite through ctest.
test: deps
	@cmake -S . -B build/sanitize -DCMAKE_BUILD_TYPE=Debug -DRG_SANITIZE=ON >/dev/null
	@cmake --build build/sanitize -j $(JOBS)
	@cd build/sanitize && ctest --output-on-failure -j $(JOBS)

# The same build, only the tests labelled fast (each under ~5 s there): for quick iterations.
test-fast: deps
	@cmake -S . -B build/sanitize -DCMAKE_BUILD_TYPE=Debug -DRG_SANITIZE=ON >/dev/null
	@cmake --build build/sanitize -j $(JOBS)
	@cd build/sanitize && ctest --output-on-failure -j $(JOBS) -L fast

# ThreadSanitizer build in build/tsan, then the tests labelled concurrency (scripts/tsan.sh).
tsan: deps
	@bash scripts/tsan.sh $(JOBS)

# libFuzzer (clang) in build/fuzz: each target of tests/fuzz for FUZZ_SECONDS (scripts/fuzz.sh).
FUZZ_SECONDS ?= 180
fuzz: deps
	@bash scripts/install-deps.sh fuzz
	@bash scripts/fuzz.sh $(FUZZ_SECONDS) build/fuzz

# A Release build installed under PREFIX (bin/, share/roughgas/schema, share/doc/roughgas,
# lib/systemd/system/roughgasd.service). DESTDIR=... stages it for packaging.
install: deps
	@cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=$(abspath $(PREFIX)) >/dev/null
	@cmake --build build -j $(JOBS)
	@cmake --install build

serve: build
	@mkdir -p $(dir $(DB))
	@if [ -x build/roughgasd ]; then \
	  echo "roughgasd on http://$(LISTEN)  (database $(DB))"; \
	  echo "try: curl -s -X POST http://$(LISTEN)/v1/jobs -d '{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":0.4}'"; \
	  exec build/roughgasd --db $(DB) --listen $(LISTEN); \
	else \
	  echo '{"kind":"theory","alpha":0.9,"beta":0,"kappa":0.4}' | build/roughgas run --local -; \
	fi

# Throughput figures (never part of the tests): theory jobs, DSMC collisions/s, HTTP load.
bench: build
	@for b in build/bench_*; do [ -x "$$b" ] || continue; echo "== $$b"; $$b; done
	@echo "== bench/bench_http.sh"; bash bench/bench_http.sh build

# The paper's DSMC cases beside the GS theory (minutes).
validate: build
	@build/validate_dsmc

# The paper's Fig. 2 from DSMC: N_r vs beta (alpha 0.9, 0.7) and vs alpha (beta 0), jackknife
# errors, beside GS (~15-20 minutes on 2 cores). PART=alpha09|alpha07|inset runs one block.
.PHONY: validate-fig2
validate-fig2: build
	@build/validate_fig2 20000 16 $(or $(PART),all)

# Event-driven MD beside DSMC and GS: Fig. 1's evolution, Fig. 4's tail, the a02 peaks at two
# densities, with each MD run's homogeneity, Enskog rate and TC checks (~10 minutes on 2 cores).
# PART=evolution|tail|peak runs one block.
.PHONY: validate-md
validate-md: build
	@build/validate_md 8000 8 $(or $(PART),all)

clean:
	rm -rf build
