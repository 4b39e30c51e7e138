# The two commands of the README, over CMake and the set-up script:
#   make demo   set-up if needed, build, then the main job on the bundled default scene
#   make test   set-up if needed, build, the whole test suite
# and the extras:
#   make asan   the unit suites under AddressSanitizer + UBSan (build-asan/)
#   make fuzz   the libFuzzer harnesses (tests/fuzz/, clang, build-fuzz/), FUZZ_SECONDS each
#   make results, make paper-figures   regenerate results/ (slow: studies, not tests)
BUILD ?= build
JOBS ?= $(shell nproc)
export CCACHE_BASEDIR := $(CURDIR)
GENERATOR := $(shell command -v ninja >/dev/null 2>&1 && echo "-G Ninja")

.PHONY: all setup build test demo asan fuzz bench results paper-figures clean

all: build

setup:
	@bash scripts/setup.sh

$(BUILD)/CMakeCache.txt: | setup
	cmake -S . -B $(BUILD) $(GENERATOR) -DCMAKE_BUILD_TYPE=Release

build: setup $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 900

demo: build
	bash scripts/demo.sh $(BUILD)

# The sanitizer build runs the unit suites of the modules in ASAN_MODULES:
# by default core (every file format and the bad-input corpus), sim, recon
# and eval, as CI runs them; `make asan ASAN_MODULES="core calib sim recon eval"`
# runs every library's suite. ASAN_EXCLUDE names tests left out: by default the
# bundled scenes' placement checks (geometry over 30k-90k-fibre wigs, the
# slowest third of sim's suite under ASan, no reader the other tests miss);
# ASAN_EXCLUDE='^$' runs them too (docs/development.md).
ASAN_MODULES ?= core sim recon eval
ASAN_TARGETS ?= $(addsuffix _tests,$(ASAN_MODULES))
ASAN_TESTS ?= ^($(subst $(eval) ,|,$(strip $(ASAN_MODULES))))/
ASAN_EXCLUDE ?= BundledScenes/
asan: setup
	cmake -S . -B build-asan $(GENERATOR) -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DHAIRLAB_SANITIZE=ON -DHAIRLAB_BUILD_BENCH=OFF
	cmake --build build-asan -j $(JOBS) --target $(ASAN_TARGETS)
	cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --output-on-failure -j $(JOBS) --timeout 1800 -LE slow -R '$(ASAN_TESTS)' -E '$(ASAN_EXCLUDE)'

# Every reader of untrusted input under libFuzzer + ASan + UBSan, one harness
# after another (scripts/fuzz.sh; FUZZERS="capture scene" picks some).
FUZZ_SECONDS ?= 60
fuzz:
	@HAIRLAB_SETUP_FUZZ=1 bash scripts/setup.sh
	FUZZ_SECONDS=$(FUZZ_SECONDS) JOBS=$(JOBS) bash scripts/fuzz.sh build-fuzz

# Every Google Benchmark executable (build/bench/bench_<module>_<what>), in
# turn; stops at the first that fails. BENCH_MIN_TIME is Google Benchmark's
# --benchmark_min_time (seconds per benchmark), BENCH_FILTER its
# --benchmark_filter (a regex of benchmark names).
BENCH_MIN_TIME ?= 0.5
BENCH_FILTER ?= .
bench: build
	@set -e; for b in $(BUILD)/bench/bench_*_*; do \
	  [ -f "$$b" ] && [ -x "$$b" ] || continue; \
	  echo "== $$b"; \
	  $$b --benchmark_min_time=$(BENCH_MIN_TIME) --benchmark_filter='$(BENCH_FILTER)'; \
	done

# The committed study tables and plots (results/README.md), and the paper's figures.
results: build
	bash scripts/run_studies.sh $(BUILD)

paper-figures: build
	bash scripts/paper_figures.sh $(BUILD)

clean:
	rm -rf $(BUILD) build-asan build-fuzz
