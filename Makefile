# SPDX-License-Identifier: MIT
# Thin wrapper over CMake: `make demo`, `make test`, `make bench`.
BUILD ?= build
FUZZ_BUILD ?= build-fuzz
ASAN_BUILD ?= build-asan
TSAN_BUILD ?= build-tsan
FUZZ_SECONDS ?= 60
INPUT ?=
OUT ?= out/demo
JOBS ?= $(shell nproc)

.PHONY: all deps configure build test unit fuzz asan tsan demo bench clean

all: build

deps:
	@scripts/install-deps

configure: deps
	@cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

# Every test: unit and integration through ctest, the fuzzers for a bounded
# time when clang is there, then the unit tests under ASan + UBSan and the
# daemon tests under TSan. Any sanitizer finding fails it.
test: build
	@cd $(BUILD) && ctest --output-on-failure -j $(JOBS)
	@$(MAKE) --no-print-directory fuzz
	@$(MAKE) --no-print-directory asan
	@$(MAKE) --no-print-directory tsan

fuzz: deps
	@if command -v clang++ >/dev/null; then \
		CXX=clang++ cmake -S . -B $(FUZZ_BUILD) -G Ninja -DFACEWIRE_FUZZ=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null && \
		cmake --build $(FUZZ_BUILD) -j $(JOBS) && \
		scripts/run-fuzzers $(FUZZ_BUILD) $(FUZZ_SECONDS); \
	else echo "fuzz: clang++ not found, fuzzers skipped"; fi

# Sanitizer stages: own build dirs, only what they run, every target instrumented
# (FACEWIRE_SANITIZE). Suppressions (third-party false positives only) in tests/sanitizers/.
SAN_SUPP := $(CURDIR)/tests/sanitizers
SAN_CMAKE = -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFACEWIRE_BUILD_BENCH=OFF
UBSAN_ENV = UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

# Every unit test binary (facewire_unit_*) under ASan + UBSan, leaks included.
asan: deps
	@start=$$(date +%s); \
	cmake -S . -B $(ASAN_BUILD) $(SAN_CMAKE) -DFACEWIRE_SANITIZE=address,undefined >/dev/null && \
	cmake --build $(ASAN_BUILD) -j $(JOBS) --target facewire_unit_tests && \
	cd $(ASAN_BUILD) && \
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:check_initialization_order=1 $(UBSAN_ENV) \
	ctest --output-on-failure -j $(JOBS) -L unit -E '^report_script$$' && \
	echo "asan: unit tests clean under ASan + UBSan in $$(( $$(date +%s) - start )) s"

# The daemons (sender, receiver, relay, and the eval and demo tools the tests call) and
# the daemon tests under TSan. Daemons write their reports to files (their stderr is
# the tests' logs): any report fails the stage, whatever the test made of the exit.
TSAN_TESTS ?= ^(Daemons|LiveSender|Attacks?)\.
# These fail under TSan on time, not on a race: latency and rate bounds, fixed sleeps
# that assume an uninstrumented sender's start-up (1.7 s here, 6 s under TSan), and a
# flood sized to what an uninstrumented receiver reads before its socket buffer fills.
TSAN_EXCLUDE ?= ^(Daemons\.UdpLosslessEqualsTheOfflineReconstruction|Daemons\.ReceiverAndSenderRestartsRecover|Attacks\.UnprovenAddressesDoNotEatAThinLinksRate|Attacks\.NewcomerFloodCostsTheLiveStreamNothing)$$
tsan: deps
	@start=$$(date +%s); \
	cmake -S . -B $(TSAN_BUILD) $(SAN_CMAKE) -DFACEWIRE_SANITIZE=thread >/dev/null && \
	cmake --build $(TSAN_BUILD) -j $(JOBS) --target facewire-sender facewire-receiver facewire-impair \
		facewire-eval facewire-make-demo facewire_integration && \
	rm -rf $(TSAN_BUILD)/tsan-reports && mkdir -p $(TSAN_BUILD)/tsan-reports && \
	cd $(TSAN_BUILD) && \
	FACEWIRE_TIMING_SLACK=4 TSAN_OPTIONS=suppressions=$(SAN_SUPP)/tsan.supp:second_deadlock_stack=1:log_path=$(abspath $(TSAN_BUILD))/tsan-reports/tsan \
	ctest --output-on-failure -L integration -R '$(TSAN_TESTS)' -E '$(TSAN_EXCLUDE)'; rc=$$?; \
	if ls tsan-reports/tsan.* >/dev/null 2>&1; then cat tsan-reports/tsan.*; \
		echo "tsan: $$(ls tsan-reports | wc -l) process(es) reported (above; in $(TSAN_BUILD)/tsan-reports/)"; exit 1; fi; \
	[ $$rc -eq 0 ] && echo "tsan: daemon tests clean under TSan in $$(( $$(date +%s) - start )) s"

demo: build
	@scripts/demo "$(INPUT)" "$(OUT)"

bench: build
	@$(BUILD)/bin/facewire_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

clean:
	rm -rf $(BUILD) $(FUZZ_BUILD) $(ASAN_BUILD) $(TSAN_BUILD)
