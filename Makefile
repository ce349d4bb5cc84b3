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

test: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q

clean:
	rm -rf $(VENV)
