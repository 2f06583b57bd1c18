# Thin wrapper over meson: `make` builds into build/, `make test` runs every test, `make demo` runs
# the whole chain on the shipped sample data. Missing Debian packages are installed when run as root.
BUILD ?= build
DEBIAN_PACKAGES = meson ninja-build pkg-config gcc libc6-dev libfftw3-dev liblapacke-dev \
  libsndfile1-dev libjansson-dev libcmocka-dev libplplot-dev plplot-driver-cairo \
  libopenblas0-pthread
# Needed by the tests only (the report is opened in headless Chromium; skipped without it).
TEST_PACKAGES = chromium
EMA = $(BUILD)/tools/ema
DEMO_OUT ?= demo-out

.PHONY: all deps test-deps build test demo bench clean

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

bench: build
	meson test -C $(BUILD) --benchmark --verbose

demo: build
	bash sample-data/demo.sh $(EMA) $(DEMO_OUT)

clean:
	rm -rf $(BUILD) $(DEMO_OUT)
