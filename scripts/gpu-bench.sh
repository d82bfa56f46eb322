#!/usr/bin/env bash
# GPU benchmark of sao-wgpu (issue "GPU"): build, check parity on the adapter found, then time
# 1920×1080, 2560×1600, 3840×2160 and 7680×4320 at r = 0.15, 1 and 4 m with GPU timestamps
# (plus a GPU-vs-CPU parity check of each radius at 1920×1080). Results go to stdout and to
# $SAO_BENCH_OUT/results.md (default out/gpu-bench/).
#
#   scripts/gpu-bench.sh [FRAMES]               build here, test, time (needs cargo)
#   scripts/gpu-bench.sh --stage DIR            build and copy stripped binaries into DIR
#   scripts/gpu-bench.sh --prebuilt DIR [FRAMES] on a machine without cargo: run DIR's binaries
#
# A machine with a GPU but no network or toolchain: run `--stage out/gpu-bin` here, carry
# out/gpu-bin there, and run `scripts/gpu-bench.sh --prebuilt out/gpu-bin`.
# Environment: WGPU_BACKEND (default vulkan), SAO_BENCH_FRAMES (default 20), SAO_BENCH_SIZES
# (e.g. 1920x1080,3840x2160), SAO_BENCH_OUT.
set -euo pipefail
cd "$(dirname "$0")/.."

export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export SAO_REQUIRE_GPU=1
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
export RUST_LOG="${RUST_LOG:-sao_wgpu=info}"
mode=build
bin_dir=""
case "${1:-}" in
  --stage) mode=stage; bin_dir="${2:?--stage DIR}"; shift 2 ;;
  --prebuilt) mode=prebuilt; bin_dir="${2:?--prebuilt DIR}"; shift 2 ;;
esac
frames="${1:-${SAO_BENCH_FRAMES:-20}}"
out="${SAO_BENCH_OUT:-out/gpu-bench}"
sizes=()
if [ -n "${SAO_BENCH_SIZES:-}" ]; then sizes=(--sizes "$SAO_BENCH_SIZES"); fi

build() {
  cargo build --release --locked -p sao-wgpu --example gpu_bench >&2
  # The parity tests' executable, built in release, located through cargo's JSON messages.
  cargo test --release --locked -p sao-wgpu --test parity --no-run --message-format=json 2>/dev/null |
    sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | tail -n 1
}

case "$mode" in
  stage)
    parity=$(build)
    target="${CARGO_TARGET_DIR:-target}"
    mkdir -p "$bin_dir"
    cp "$target/release/examples/gpu_bench" "$bin_dir/gpu_bench"
    cp "$parity" "$bin_dir/parity"
    strip "$bin_dir/gpu_bench" "$bin_dir/parity" 2>/dev/null || true
    ls -la "$bin_dir"
    exit 0
    ;;
  build)
    parity=$(build)
    bench="${CARGO_TARGET_DIR:-target}/release/examples/gpu_bench"
    ;;
  prebuilt)
    parity="$bin_dir/parity"
    bench="$bin_dir/gpu_bench"
    ;;
esac

mkdir -p "$out"
{
  echo "## $(date -u '+%Y-%m-%d %H:%M UTC'), $(uname -n)"
  if command -v nvidia-smi >/dev/null 2>&1; then
    nvidia-smi --query-gpu=name,driver_version,clocks.max.sm,memory.total --format=csv,noheader
  fi
} | tee "$out/results.md"

echo "== parity (GPU vs CPU, every pass) ==" >&2
"$parity" --test-threads=2 --nocapture 2>&1 | tee "$out/parity.log" | grep -E "adapter|test result|FAILED|panicked" >&2 || true
grep -q "test result: ok" "$out/parity.log" || { echo "parity tests failed: see $out/parity.log" >&2; exit 1; }

echo "== timing ($frames frames per case) ==" >&2
"$bench" --frames "$frames" --check "${sizes[@]}" | tee -a "$out/results.md"
