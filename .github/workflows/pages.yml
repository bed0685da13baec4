# Publishes the browser designer to GitHub Pages: the static site of `scripts/build-web --site`,
# built on Debian 12 as the README's commands are (README, "Publish the designer"). An example to
# start from: in the repository's settings, Pages -> Source: GitHub Actions. Any other static host
# (a school's web server) takes the same folder, at any path.
name: pages
on:
  push:
    branches: [main]
  workflow_dispatch:
permissions:
  contents: read
  pages: write
  id-token: write
concurrency:
  group: pages
  cancel-in-progress: true
jobs:
  build:
    runs-on: ubuntu-latest
    container: debian:12
    steps:
      - name: Tools the checkout and rustup need
        run: apt-get update -q && apt-get install -y -q --no-install-recommends git ca-certificates curl
      - uses: actions/checkout@v4
      - name: Rust (native; the wasm32 build uses Debian's rustc-web, which scripts/setup installs)
        run: curl -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal
      - name: Set up (scripts/setup) and build the site
        run: |
          export PATH="$HOME/.cargo/bin:$PATH"
          scripts/setup
          scripts/build-web --site site
      - uses: actions/upload-pages-artifact@v3
        with:
          path: site
  deploy:
    needs: build
    runs-on: ubuntu-latest
    environment:
      name: github-pages
      url: ${{ steps.deployment.outputs.page_url }}
    steps:
      - id: deployment
        uses: actions/deploy-pages@v4
