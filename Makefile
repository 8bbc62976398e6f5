# SPDX-License-Identifier: MIT
# Thin wrapper over CMake: `make demo`, `make test`, `make bench`.
BUILD ?= build
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 60
INPUT ?=
OUT ?= out/demo
JOBS ?= $(shell nproc)

.PHONY: all deps configure build test unit fuzz demo bench clean

all: build

deps:
	@scripts/install-deps

configure: deps
	@cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

# Every test: unit and integration through ctest, then the decoder fuzzers
# for a bounded time when clang is there.
test: build
	@cd $(BUILD) && ctest --output-on-failure -j $(JOBS)
	@$(MAKE) --no-print-directory fuzz

fuzz: deps
	@if command -v clang++ >/dev/null; then \
		CXX=clang++ cmake -S . -B $(FUZZ_BUILD) -G Ninja -DFACEWIRE_FUZZ=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null && \
		cmake --build $(FUZZ_BUILD) -j $(JOBS) && \
		scripts/run-fuzzers $(FUZZ_BUILD) $(FUZZ_SECONDS); \
	else echo "fuzz: clang++ not found, fuzzers skipped"; fi

demo: build
	@scripts/demo "$(INPUT)" "$(OUT)"

bench: build
	@$(BUILD)/bin/facewire_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

clean:
	rm -rf $(BUILD) $(FUZZ_BUILD)
