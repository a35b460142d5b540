# make book : build the HTML book into _build/html (creates .venv from requirements.txt, fetches MathJax offline)
# make test : every test: the unit tests, then pytest --nbval-lax notebooks/ at smoke budget
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
export MUJOCO_GL ?= egl
# TORCH_INDEX=https://download.pytorch.org/whl/cpu: take requirements.txt's torch from that index (its CPU build)
TORCH_INDEX ?=

$(BIN)/activate: requirements.txt pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(if $(TORCH_INDEX),$(BIN)/pip install -q "$(shell grep '^torch==' requirements.txt)" --index-url $(TORCH_INDEX))
	$(BIN)/pip install -q -r requirements.txt
	touch $(BIN)/activate

venv: $(BIN)/activate

# MathJax and the ipywidgets HTML manager, from the npm registry, served from the book's own files
_vendor/mathjax/tex-chtml.js:
	mkdir -p .book_deps _vendor
	npm install --silent --no-audit --no-fund --prefix .book_deps mathjax@3 @jupyter-widgets/html-manager@1 requirejs@2
	rm -rf _vendor/mathjax && cp -r .book_deps/node_modules/mathjax/es5 _vendor/mathjax
	cp .book_deps/node_modules/requirejs/require.js _vendor/require.min.js
	cp .book_deps/node_modules/@jupyter-widgets/html-manager/dist/embed-amd.js _vendor/embed-amd.js

static: _vendor/mathjax/tex-chtml.js

book: venv static
	$(BIN)/jupyter-book build . -W --keep-going

test: venv
	$(BIN)/python -m pytest -q tests/
	$(BIN)/python -m pytest -q --nbval-lax notebooks/

browser-test: venv
	$(BIN)/python tests/browser/check_book.py _build/html

clean:
	rm -rf _build

.PHONY: venv static book test browser-test clean
