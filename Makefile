# The two commands of the README: `make study` and `make test`.
# Both install any missing Debian package first, then build (Release) into build/.
# `make test` then also runs every test under AddressSanitizer and UndefinedBehaviorSanitizer
# (build-asan/) and each fuzzer for FUZZ_SECONDS (build-fuzz/, clang); any report fails it.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
FUZZ_SECONDS ?= 60
SANITIZER_ENV = ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1 \
                UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

.PHONY: all deps build study test test-release test-sanitize fuzz bench clean

all: build

deps:
	scripts/install-deps

build: deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD_DIR) -j $(JOBS)

study: build
	./$(BUILD_DIR)/fjtune study

test: test-release test-sanitize fuzz

test-release: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

test-sanitize: deps
	cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFJTUNE_SANITIZE=ON -DFJTUNE_BUILD_BENCH=OFF
	cmake --build build-asan -j $(JOBS)
	cd build-asan && $(SANITIZER_ENV) ctest --output-on-failure -j $(JOBS) --timeout 1800

fuzz: deps
	CC=clang CXX=clang++ cmake -S . -B build-fuzz -DFJTUNE_FUZZ=ON -DBUILD_TESTING=OFF -DFJTUNE_BUILD_BENCH=OFF \
	  -DCMAKE_BUILD_TYPE=RelWithDebInfo
	cmake --build build-fuzz -j $(JOBS) --target fjtune_fuzz_config fjtune_fuzz_log fjtune_fuzz_gains
	scripts/run-fuzzers build-fuzz $(FUZZ_SECONDS)

bench: build
	./$(BUILD_DIR)/bench/fjtune_bench
	scripts/bench-long-run $(BUILD_DIR)/fjtune

clean:
	rm -rf $(BUILD_DIR) build-asan build-fuzz
