# Thin wrapper over CMake. `make serve` and `make test` do everything on a fresh Debian 12.
JOBS    ?= $(shell nproc 2>/dev/null || echo 2)
DB      ?= var/roughgas.db
LISTEN  ?= 127.0.0.1:8080

.PHONY: all deps build test serve bench validate clean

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

clean:
	rm -rf build
