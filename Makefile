# The two commands of the README: `make study` and `make test`.
# Both install any missing Debian package first, then build (Release) into build/.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)

.PHONY: all deps build study test bench clean

all: build

deps:
	scripts/install-deps

build: deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD_DIR) -j $(JOBS)

study: build
	./$(BUILD_DIR)/fjtune study

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

bench: build
	./$(BUILD_DIR)/bench/fjtune_bench
	scripts/bench-long-run $(BUILD_DIR)/fjtune

clean:
	rm -rf $(BUILD_DIR)
