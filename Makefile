# Two targets a fresh machine needs: `make run` and `make test`.
# Each creates .venv (once), installs what it needs, then does its job.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: run test install clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	@# mediapipe pulls opencv-contrib-python, a GUI build that needs libGL, into the
	@# same cv2/ as opencv-python-headless; reinstalling the headless wheel last
	@# leaves one headless cv2 that imports on machines without display libraries.
	$(BIN)/pip install --quiet --no-deps --force-reinstall \
		"opencv-python-headless==$$($(BIN)/python -c 'import importlib.metadata as m; print(m.version("opencv-python-headless"))')"
	rm -f $(VENV)/.installed-*; touch $@

install: $(STAMP)

run: $(STAMP)
	$(BIN)/facevalue run

# Four workers on two cores: much of the suite waits rather than computes (real
# subprocesses, real terminals, Textual's pilot waiting for the app to idle), and
# two workers left the cores idle through it. Alternated on this machine
# (2026-12-21, load 7-12 from nice-19 jobs): -n 2 157, 172, 174 s of test time,
# -n 4 110, 138, 144 s (225 s in a heavier spell); -n 6 was slower (232 s against
# 216 s: more collection and contention). worksteal hands a worker's remaining
# tests to an idle one: the four ended within 2 s of each other.
test: $(STAMP)
	$(BIN)/python -m pytest -n 4 --dist worksteal -q

clean:
	rm -rf $(VENV)
