# Build the documentation site (scripts/build-docs: Sphinx, warnings are
# errors) on every pull request and push; publish it to GitHub Pages from
# main. The same script runs in .ci/run.
name: docs

on:
  push:
    branches: [main]
  pull_request:
  workflow_dispatch:

permissions:
  contents: read

concurrency:
  group: docs-${{ github.ref }}
  cancel-in-progress: true

jobs:
  build:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - uses: dtolnay/rust-toolchain@stable
      - name: Install chromaseg (release wheel)
        run: |
          python -m pip install --quiet "maturin>=1.7,<2"
          python -m maturin build --release --out dist
          python -m pip install "$(ls dist/chromaseg-*.whl)[demo]"
      - name: Build the site
        run: PYTHON=python bash scripts/build-docs
      - uses: actions/upload-pages-artifact@v3
        with:
          path: docs/site/_build/html

  publish:
    if: github.event_name == 'push' && github.ref == 'refs/heads/main'
    needs: build
    runs-on: ubuntu-latest
    permissions:
      pages: write
      id-token: write
    environment:
      name: github-pages
      url: ${{ steps.deployment.outputs.page_url }}
    steps:
      - id: deployment
        uses: actions/deploy-pages@v4
