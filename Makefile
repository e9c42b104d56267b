# The two commands of the README: `make demo` (the bundled example) and `make test` (every test).
# Both install what is missing first (tools/setup.sh: Debian packages, the Python venv).
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: all setup configure build demo test sanitize clean

all: build

setup:
	@bash tools/setup.sh

configure: setup
	@test -f $(BUILD)/CMakeCache.txt || cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

demo: build
	$(BUILD)/delight info examples/cornell-box/scene.xml
	$(BUILD)/delight render examples/cornell-box/scene.xml --spp 16 -o out/cornell-box/views
	@if [ -d examples/cornell-box/views ]; then \
	  echo "recovering the albedo from the Mitsuba-rendered views in examples/cornell-box/views"; \
	  $(BUILD)/delight recover examples/cornell-box/scene.xml --images examples/cornell-box/views \
	    -o out/cornell-box/recovered --force && \
	  $(BUILD)/delight evaluate out/cornell-box/recovered --truth examples/cornell-box/scene.xml --views && \
	  echo "wrote out/cornell-box/recovered (textures/, maps/, meshes/, scene.xml, report.json, evaluation.json, report.html)"; \
	fi

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# The whole suite under AddressSanitizer + UndefinedBehaviorSanitizer.
sanitize: setup
	@test -f build-asan/CMakeCache.txt || cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDELIGHT_SANITIZE=ON
	@cmake --build build-asan -j $(JOBS)
	cd build-asan && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j $(JOBS)

clean:
	rm -rf $(BUILD) build-asan out
