# The commands of the README. Each installs any missing Debian package first, then builds
# (Release) into build/:
#   make            build everything (the executable, libraries, tests, benchmarks, Python module)
#   make study      build only the fjtune executable and run the study into build/study-report (STUDY_OUT;
#                   untracked: the checkout stays clean, and the build does not call itself -dirty)
#   make study-results  the same into results/study, the committed copy the README links: run it
#                   deliberately on a clean tree when the study's numbers change, and commit the result
#   make test       the fast and cli tests (ctest -L 'fast|cli'), a few minutes
#   make check      every release test (slow too), then the fast and cli tests under AddressSanitizer
#                   and UndefinedBehaviorSanitizer (build-asan/; the slow tier, and the three tests
#                   labelled unsanitized in tests/labels.cmake, repeat their code paths at ten times
#                   the cost), then each fuzzer for FUZZ_SECONDS
#                   (build-fuzz/, clang); any failure or sanitizer report fails it. CI runs this.
#   make install    cmake --install into PREFIX (default /usr/local): bin/fjtune, headers,
#                   libraries, lib/cmake/fjtune, the Python module, the bash completion
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
PREFIX ?= /usr/local
FUZZ_SECONDS ?= 60
STUDY_OUT ?= $(BUILD_DIR)/study-report
WERROR ?= OFF
# The sanitizer build's optimisation: -O1 with line tables (what the sanitizers' stack traces need)
# compiles the arm's loop instantiations about three times faster than RelWithDebInfo's -O2 -g.
SANITIZE_OPT ?= -O1 -g1 -DNDEBUG
# The fuzzers' build likewise (clang: line tables only).
FUZZ_OPT ?= -O1 -gline-tables-only -DNDEBUG
CCACHE := $(shell command -v ccache 2>/dev/null)
CMAKE_FLAGS = -DFJTUNE_WERROR=$(WERROR) $(if $(CCACHE),-DCMAKE_CXX_COMPILER_LAUNCHER=$(CCACHE))
SANITIZER_ENV = ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1 \
                UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

.PHONY: all deps configure build study study-results test check test-release test-sanitize fuzz install bench clean

all: build

deps:
	scripts/install-deps

configure: deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

study: configure
	cmake --build $(BUILD_DIR) -j $(JOBS) --target fjtune
	./$(BUILD_DIR)/fjtune study --out $(STUDY_OUT)

study-results: configure
	@git diff --quiet HEAD -- || { echo "make study-results: the tree has uncommitted changes; commit them first, or the committed reports would name a <hash>-dirty build" >&2; exit 2; }
	cmake --build $(BUILD_DIR) -j $(JOBS) --target fjtune
	./$(BUILD_DIR)/fjtune study --out results/study

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) -L 'fast|cli'

check: test-release test-sanitize fuzz

test-release: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

test-sanitize: deps
	cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=$(SANITIZE_OPT)" \
	  -DFJTUNE_SANITIZE=ON -DFJTUNE_BUILD_BENCH=OFF \
	  -DFJTUNE_PYTHON=OFF $(CMAKE_FLAGS)
	cmake --build build-asan -j $(JOBS)
	cd build-asan && $(SANITIZER_ENV) ctest --output-on-failure -j $(JOBS) --timeout 1800 -L 'fast|cli' -LE unsanitized

fuzz: deps
	CC=clang CXX=clang++ cmake -S . -B build-fuzz -DFJTUNE_FUZZ=ON -DBUILD_TESTING=OFF -DFJTUNE_BUILD_BENCH=OFF \
	  -DFJTUNE_PYTHON=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=$(FUZZ_OPT)" $(CMAKE_FLAGS)
	cmake --build build-fuzz -j $(JOBS) --target fjtune_fuzz_config fjtune_fuzz_log fjtune_fuzz_gains
	scripts/run-fuzzers build-fuzz $(FUZZ_SECONDS)

install: build
	cmake --install $(BUILD_DIR) --prefix $(PREFIX)

bench: build
	./$(BUILD_DIR)/bench/fjtune_bench
	scripts/bench-long-run $(BUILD_DIR)/fjtune

clean:
	rm -rf $(BUILD_DIR) build-asan build-fuzz
