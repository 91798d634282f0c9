# voxray: `make run` renders the built-in head to voxray.png, `make test` runs
# the whole suite. Both first make sure a Vulkan loader and driver exist,
# installing lavapipe (Mesa's CPU Vulkan driver) if none is found.

CARGO ?= cargo
LVP_ICD := /usr/share/vulkan/icd.d/lvp_icd.x86_64.json
APT_PACKAGES := mesa-vulkan-drivers libvulkan1 vulkan-validationlayers fonts-dejavu-core
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

# Tests pin lavapipe when it is there: its filtering is exact, which the
# tolerances rely on. `make run` leaves the choice to voxray (GPU first).
# Decided after `setup`, which may have just installed it.
PIN_LAVAPIPE = $$( [ -f $(LVP_ICD) ] && echo VK_DRIVER_FILES=$(LVP_ICD) )

.PHONY: setup setup-test setup-mpi build run test test-mpi python-test bench fuzz lint fmt clean

# Install Debian packages by name if missing (sudo when not root).
define apt_install
	echo "installing: $(1)"; \
	$(SUDO) apt-get update -qq && \
	DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $(1)
endef

# A Vulkan loader and at least one driver; lavapipe if there is none.
setup:
	@if ! ldconfig -p | grep -q 'libvulkan\.so\.1' || \
	    ! ls /usr/share/vulkan/icd.d/*.json /etc/vulkan/icd.d/*.json 2>/dev/null | grep -q .; then \
		$(call apt_install,mesa-vulkan-drivers libvulkan1); \
	fi

# Tests also need lavapipe itself (they pin it) and the validation layer.
setup-test: setup
	@missing=""; \
	for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then $(call apt_install,$$missing); fi

build: setup
	$(CARGO) build --release

run: build
	./target/release/voxray render -o voxray.png --zoom 1.5
	@echo "wrote voxray.png"

test: setup-test
	env $(PIN_LAVAPIPE) $(CARGO) test --release
	$(MAKE) python-test
	$(MAKE) test-mpi

# Sort-last across MPI ranks (the `mpi` feature): Open MPI, and libclang for
# the mpi crate's bindings; tests/mpi.rs runs `mpirun -np 2` and `-np 4` here.
# Last in `make test`: its build (the same target folder) links MPI into
# target/release/voxray.
MPI_PACKAGES := openmpi-bin libopenmpi-dev libclang-dev
setup-mpi:
	@missing=""; \
	for p in $(MPI_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then $(call apt_install,$$missing); fi

test-mpi: setup-test setup-mpi
	env $(PIN_LAVAPIPE) $(CARGO) test --release --features mpi --test mpi

# The Python package, installed as a user would (`pip install ./python`,
# maturin fetched from PyPI) into a venv under target/, then its pytest
# suite (which also runs the binary `cargo test` built).
PYTHON ?= python3
PY_VENV := target/python-venv
python-test: setup-test
	@[ -x $(PY_VENV)/bin/pip ] || $(PYTHON) -m venv $(PY_VENV) || \
		{ $(call apt_install,python3-venv); $(PYTHON) -m venv $(PY_VENV); }
	$(PY_VENV)/bin/pip install -q pytest nibabel pillow ./python
	env $(PIN_LAVAPIPE) $(PY_VENV)/bin/python -m pytest -q python/tests

bench: setup-test
	env $(PIN_LAVAPIPE) $(CARGO) bench

# Every reader's fuzzer for FUZZ_SECONDS each (cargo-fuzz, libFuzzer).
FUZZ_SECONDS ?= 60
fuzz:
	fuzz/run.sh $(FUZZ_SECONDS)

lint: setup-mpi
	$(CARGO) fmt --all --check
	$(CARGO) clippy --release --workspace --all-targets -- -D warnings
	$(CARGO) clippy --release --features mpi --all-targets -- -D warnings

fmt:
	$(CARGO) fmt --all

clean:
	$(CARGO) clean
