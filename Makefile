# voxray: `make run` renders the built-in head to voxray.png, `make test` runs
# the whole suite. Both first make sure a Vulkan loader and driver exist,
# installing lavapipe (Mesa's CPU Vulkan driver) if none is found.

CARGO ?= cargo
LVP_ICD := /usr/share/vulkan/icd.d/lvp_icd.x86_64.json
APT_PACKAGES := mesa-vulkan-drivers libvulkan1 vulkan-validationlayers
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

# Tests pin lavapipe when it is there: its filtering is exact, which the
# tolerances rely on. `make run` leaves the choice to voxray (GPU first).
# Decided after `setup`, which may have just installed it.
PIN_LAVAPIPE = $$( [ -f $(LVP_ICD) ] && echo VK_DRIVER_FILES=$(LVP_ICD) )

.PHONY: setup build run test bench lint fmt clean

setup:
	@missing=""; \
	for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
		echo "installing:$$missing"; \
		$(SUDO) apt-get update -qq && \
		DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; \
	fi

build: setup
	$(CARGO) build --release

run: build
	./target/release/voxray render -o voxray.png --zoom 1.5
	@echo "wrote voxray.png"

test: setup
	env $(PIN_LAVAPIPE) $(CARGO) test --release

bench: setup
	env $(PIN_LAVAPIPE) $(CARGO) bench

lint:
	$(CARGO) fmt --check
	$(CARGO) clippy --release --all-targets -- -D warnings

fmt:
	$(CARGO) fmt

clean:
	$(CARGO) clean
