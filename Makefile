# Thin wrapper over meson: `make` builds into build/, `make test` runs every test, `make demo` runs
# the whole chain on the shipped sample data. Missing Debian packages are installed when run as root.
BUILD ?= build
DEBIAN_PACKAGES = meson ninja-build pkg-config gcc libc6-dev libfftw3-dev liblapacke-dev \
  libsndfile1-dev libjansson-dev libcmocka-dev libplplot-dev plplot-driver-cairo \
  libopenblas0-pthread
# Needed by the tests only (the report is opened in headless Chromium; skipped without it).
TEST_PACKAGES = chromium
# Needed by the CI jobs beyond `make test`: clang and its runtimes for the fuzzers, valgrind.
CI_PACKAGES = clang libclang-rt-14-dev valgrind
ASAN_BUILD ?= build-asan
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 30
EMA = $(BUILD)/tools/ema
DEMO_OUT ?= demo-out

MUTATE_DIR ?= $(BUILD)-mutate
MUTATE_JOBS ?= 2

.PHONY: all deps test-deps ci-deps build test test-asan test-valgrind fuzz-smoke demo bench clean \
  mutate

all: build

deps:
	@missing=""; for p in $(DEBIAN_PACKAGES); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	  else \
	    echo "missing Debian packages; run: sudo apt-get install -y$$missing"; exit 1; \
	  fi; \
	fi

$(BUILD)/build.ninja:
	meson setup $(BUILD)

build: deps $(BUILD)/build.ninja
	ninja -C $(BUILD)

test-deps:
	-@$(MAKE) --no-print-directory deps DEBIAN_PACKAGES="$(TEST_PACKAGES)"

test: build test-deps
	meson test -C $(BUILD) --print-errorlogs

ci-deps:
	@$(MAKE) --no-print-directory deps DEBIAN_PACKAGES="$(CI_PACKAGES)"

# The whole suite under AddressSanitizer + UndefinedBehaviorSanitizer, leaks included.
test-asan: deps test-deps
	[ -f $(ASAN_BUILD)/build.ninja ] || meson setup $(ASAN_BUILD) -Db_sanitize=address,undefined -Db_lundef=false
	ninja -C $(ASAN_BUILD)
	ASAN_OPTIONS=detect_leaks=1 LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp:print_suppressions=0 \
	  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
	  meson test -C $(ASAN_BUILD) --print-errorlogs --timeout-multiplier 3

# The end-to-end tests with every ema run under valgrind memcheck: no error, no leak.
test-valgrind: ci-deps build
	meson test -C $(BUILD) --setup valgrind --suite cli --suite bad-input --print-errorlogs

# Each libFuzzer harness for FUZZ_SECONDS (fuzz/build.sh, fuzz/run.sh; docs/reliability.md).
fuzz-smoke: ci-deps deps
	bash fuzz/build.sh $(FUZZ_BUILD)
	bash fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

# The mutation check (tests/mutate/): each breakage of tests/mutate/mutants.txt applied to a copy
# of the tree in $(MUTATE_DIR), rebuilt, and run against the tests that should catch it; ends
# with "N of M caught". Not part of `make test`. MUTANTS=name,... runs only those; results of an
# unchanged tree are reused (MUTATE_FRESH=1 starts over).
mutate: deps test-deps
	python3 tests/mutate/mutate.py --dir $(MUTATE_DIR) --jobs $(MUTATE_JOBS) \
	  $(if $(MUTANTS),--only $(MUTANTS)) $(if $(MUTATE_FRESH),--fresh)

bench: build
	meson test -C $(BUILD) --benchmark --verbose

demo: build
	bash sample-data/demo.sh $(EMA) $(DEMO_OUT)

clean:
	rm -rf $(BUILD) $(DEMO_OUT) $(ASAN_BUILD) $(FUZZ_BUILD) $(MUTATE_DIR)
