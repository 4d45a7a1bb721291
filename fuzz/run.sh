#!/usr/bin/env bash
# Seeds every fuzz target's corpus from the shared fixtures (into fuzz/corpus, which git ignores: the
# fixtures' licences forbid copying them into the repository) and runs each target for SECONDS (600
# by default) with libFuzzer's memory limits, one job per target at a time.
#
#   fuzz/run.sh [SECONDS] [TARGET...]      e.g. fuzz/run.sh 60 pickle pt_read
#
# Needs cargo-fuzz (cargo install cargo-fuzz); runs on a stable toolchain through RUSTC_BOOTSTRAP.
# A crash leaves its input under fuzz/artifacts/TARGET/; replay it with
#   fuzz/target/x86_64-unknown-linux-gnu/release/TARGET fuzz/artifacts/TARGET/crash-…
set -euo pipefail
cd "$(dirname "$0")"
seconds="${1:-600}"
shift || true
fixtures="${OHGESTURE_FIXTURES:-../../shared/fixtures}"
export RUSTC_BOOTSTRAP=1 ASAN_OPTIONS=detect_odr_violation=0

declare -A seeds=(
    [bvh_parse]="bvh/*.bvh zeggs/Geno_bind.bvh golden/dsg_pose2bvh_out.bvh"
    [npy_read]=""
    [npz_read]=""
    [audio_decode]="speech/mfa_dummy_1s.wav speech/mfa_michael.flac speech/praatio_bobby_48k.wav"
    [transcript_parse]="speech/*.TextGrid speech/*.json speech/*.tsv speech/*.lab speech/*.txt"
    [pickle]=""
    [pt_read]=""
    [safetensors_read]=""
    [word_vectors]="vectors/gensim_lee_fasttext.bin vectors/gensim_test_glove.txt"
    [config_read]="golden/wavlm_small_hf_config.json"
    [serve_http]=""
)
# Seeds written here (the real checkpoints and archives are megabytes; see seeds.py).
python3 seeds.py corpus
extra_seeds() {
    case "$1" in
        pickle) python3 -c 'import sys, zipfile
z = zipfile.ZipFile(sys.argv[2])
n = [m for m in z.namelist() if m.endswith("data.pkl")][0]
open(sys.argv[1] + "/data.pkl", "wb").write(z.read(n))' "$2" "$fixtures/golden/wavlm_small_unilm.pt" ;;
        config_read)
            printf 'lr = 0.0003\nbatch = 8\nsteps = 100\nseed = 1\n\n[model]\nvariant = "dsg"\n' >"$2/train.toml"
            printf 'variant = "ohgesture"\n' >"$2/model.toml" ;;
    esac
}

targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${!seeds[@]}")

# Build once, then run the binaries: `cargo fuzz run` would rebuild whenever a source changes.
cargo fuzz build -a
bin=target/x86_64-unknown-linux-gnu/release

for target in "${targets[@]}"; do
    corpus="corpus/$target"
    mkdir -p "$corpus"
    for pattern in ${seeds[$target]}; do
        for f in "$fixtures"/$pattern; do
            [ -f "$f" ] && cp -n "$f" "$corpus/" 2>/dev/null || true
        done
    done
    extra_seeds "$target" "$corpus"
    echo "== $target: ${seconds}s =="
    mkdir -p "artifacts/$target"
    "$bin/$target" "$corpus" -artifact_prefix="artifacts/$target/" -max_total_time="$seconds" -rss_limit_mb=2048 \
        -malloc_limit_mb=1024 -max_len=65536 -timeout=10 -print_final_stats=1 >"artifacts/$target.log" 2>&1 \
        || echo "== $target: FOUND A CRASH, see fuzz/artifacts/$target.log =="
    grep -E '^(Done|stat::|SUMMARY)' "artifacts/$target.log" || true
done
