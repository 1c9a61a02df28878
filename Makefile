# cricket-gym: the commands the README names.
#   make demo   - the main job on the built-in defaults (cricket-gym demo)
#   make test   - every test (Rust and Python); installs what it needs first
#   make bench  - speed and memory figures (docs/performance.md)
#   make lint   - cargo fmt, clippy -D warnings, ruff
#   make soak   - a long random-action soak of every environment (cricket-gym soak)

PYTHON ?= python3.11
VENV   ?= .venv
PY     := $(VENV)/bin/python
# DISTRIBUTED=0 (for a new .venv) leaves out Ray RLlib (the distributed extra, about 670 MB
# and 40 s): tests/test_rllib.py's Ray tests are then skipped.
DISTRIBUTED ?= 1
RAY_SPEC := "ray[rllib]>=2.61,<3"
RAY_DEPS := $(if $(filter 1,$(DISTRIBUTED)),$(RAY_SPEC))
CARGO  ?= cargo

.PHONY: demo test test-rust test-python browser bench soak lint setup clean

# A virtual environment with the build, runtime and test dependencies (maturin, numpy,
# matplotlib, gymnasium, stable-baselines3 with torch, moviepy for videos, pyyaml, tensorboard,
# tqdm and rich for training, rl_zoo3 (its command is tested), pytest, hypothesis, ruff, viser
# for the 3D browser replay and selenium for its browser test, and Ray RLlib unless
# DISTRIBUTED=0).
$(VENV)/.deps: pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (set PYTHON=...)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet "maturin>=1.7,<2" "numpy>=1.24" "matplotlib>=3.7" "pytest>=7" "hypothesis>=6.100" "ruff>=0.6" \
		"gymnasium>=1.1" "stable-baselines3>=2.4" "moviepy>=1.0" \
		"pyyaml>=6" "tensorboard>=2.10" "tqdm>=4.60" "rich>=12" "rl_zoo3>=2.4" \
		"viser>=1.0" "selenium>=4.20" $(RAY_DEPS)
	touch $@

# (Re)build the extension in place: cheap when nothing changed.
setup: $(VENV)/.deps
	$(PY) -m pip install --quiet --no-build-isolation --no-deps -e .

# The scripted climb table, a short PPO fine-tune and the scripted/short/pretrained table.
demo: setup
	$(VENV)/bin/cricket-gym demo

test: test-rust test-python

test-rust:
	$(CARGO) test --workspace

test-python: setup browser
	$(PY) -m pytest -q

# Headless Chromium and its WebDriver for the browser tests of the 3D replay
# (tests/test_replay.py): Debian's chromium and chromium-driver, installed with apt-get when
# missing (as root; about 45 s). Where they cannot be installed those tests are skipped and
# say why (under CI=true they fail instead).
browser:
	@if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then \
		echo "browser tests: chromium and chromedriver found"; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
		echo "browser tests: installing chromium and chromium-driver (apt-get)"; \
		{ apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
			chromium chromium-driver >/dev/null; } || \
			echo "browser tests: apt-get could not install chromium; they will be skipped"; \
	else \
		echo "browser tests: no chromium/chromedriver and no root apt-get to install them; they will be skipped"; \
	fi

# The reference (Gymnasium's MuJoCo Ant-v5) runs in the same invocation: this machine's speed
# drifts between runs, so the project's figures are read as ratios to it.
bench: $(VENV)/.deps
	$(PY) -m pip install --quiet "gymnasium[mujoco]>=1.0"
	$(CARGO) run --release --example bench_report
	$(PY) tools/bench_reference.py
	$(MAKE) setup
	$(PY) tools/bench_envs.py
	$(PY) tools/bench_train.py
	$(CARGO) bench -p cricket_env --bench sim

# One million random-action steps over the three environments and the vector environment.
soak: setup
	$(VENV)/bin/cricket-gym soak

lint: $(VENV)/.deps
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings
	$(CARGO) clippy -p cricket_env --features python -- -D warnings
	$(VENV)/bin/ruff check cricket_gym tests tools
	$(VENV)/bin/ruff format --check cricket_gym tests tools

clean:
	rm -rf $(VENV) target
