#!/usr/bin/env bash
# Writes the fuzzers' seed corpora (fuzz/corpus/<target>/) from real files: the project's
# assets, the shared BVH, speech and NAO files, and small files the project's own commands
# write (a packed corpus, MOSEI-layout .csd streams). Usage: bash fuzz/seeds.sh RGVLMD [SHARED]
#   RGVLMD  the rgvlmd binary (for the HDF5 and .csd seeds)
#   SHARED  the shared folder (default ../shared)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
bin=${1:?usage: seeds.sh RGVLMD [SHARED]}
shared=${2:-$root/../shared}
out=$here/corpus
rm -rf "$out"
mkdir -p "$out"/{bvh_reader,textgrid,gentle_json,word_tsv,plan_json,toml_configs,urdf,wav,model_file,hdf5_corpus,csd}

cp "$root"/assets/motion/*.bvh "$shared"/data/bvh/*.bvh "$out/bvh_reader/"
cp "$shared"/data/speech/tts_align_process.tsv "$shared"/data/speech/tts_align.txt "$out/word_tsv/"
cp "$root"/assets/plans/*.json "$out/plan_json/"
cp "$root"/assets/nao/nao.urdf "$shared"/reference/nao/nao_v50_official.urdf "$out/urdf/"
cp "$root"/assets/models/v2/none.safetensors "$out/model_file/"

# Each TOML config behind the selector byte that picks its reader (fuzz_targets/toml_configs.rs).
i=0
for f in policy retarget rapid_motion gesture_styles gesture_styles_v2 act_patterns arousal; do
  { printf "\\x$(printf %02x $i)"; cat "$root/assets/config/$f.toml"; } > "$out/toml_configs/$f"
  i=$((i + 1))
done

# The shared alignment as a long and a short TextGrid and as Gentle JSON; small WAVs of every
# sample format the reader takes, beside the shared recording.
python3 - "$shared/data/speech/tts_align_process.tsv" "$out" <<'PY'
import json, math, struct, sys, wave
tsv, out = sys.argv[1], sys.argv[2]
words = [(float(a), float(b), w) for a, b, w in (l.split() for l in open(tsv) if l.strip())]
end = words[-1][1]
long = ['File type = "ooTextFile"', 'Object class = "TextGrid"', '', 'xmin = 0', f'xmax = {end}',
        'tiers? <exists>', 'size = 1', 'item []:', '    item [1]:', '        class = "IntervalTier"',
        '        name = "words"', '        xmin = 0', f'        xmax = {end}',
        f'        intervals: size = {len(words)}']
for i, (a, b, w) in enumerate(words, 1):
    long += [f'        intervals [{i}]:', f'            xmin = {a}', f'            xmax = {b}',
             f'            text = "{w}"']
open(f"{out}/textgrid/long.TextGrid", "w").write("\n".join(long) + "\n")
short = ['File type = "ooTextFile"', 'Object class = "TextGrid"', '', '0', str(end), '<exists>', '1',
         '"IntervalTier"', '"words"', '0', str(end), str(len(words))]
for a, b, w in words:
    short += [str(a), str(b), f'"{w}"']
open(f"{out}/textgrid/short.TextGrid", "w").write("\n".join(short) + "\n")
gentle = {"transcript": " ".join(w for _, _, w in words), "words": [
    {"alignedWord": w.lower(), "case": "success", "start": a, "end": b, "word": w,
     "startOffset": 0, "endOffset": len(w)} for a, b, w in words]}
gentle["words"].append({"case": "not-found-in-audio", "word": "um", "startOffset": 0, "endOffset": 2})
json.dump(gentle, open(f"{out}/gentle_json/gentle.json", "w"))
tone = [math.sin(2 * math.pi * 220 * k / 8000) * 0.5 for k in range(400)]
for name, width, channels in [("pcm16_mono", 2, 1), ("pcm8_stereo", 1, 2), ("pcm24_mono", 3, 1)]:
    with wave.open(f"{out}/wav/{name}.wav", "wb") as f:
        f.setnchannels(channels); f.setsampwidth(width); f.setframerate(8000)
        frames = bytearray()
        for s in tone:
            for _ in range(channels):
                if width == 1:
                    frames += struct.pack("<B", int(128 + s * 127))
                else:
                    frames += int(s * (2 ** (8 * width - 1) - 1)).to_bytes(width, "little", signed=True)
        f.writeframes(bytes(frames))
data = b"".join(struct.pack("<f", s) for s in tone)
fmt = struct.pack("<HHIIHH", 3, 1, 8000, 32000, 4, 32)
riff = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt + b"data" + struct.pack("<I", len(data)) + data
open(f"{out}/wav/float32_mono.wav", "wb").write(b"RIFF" + struct.pack("<I", len(riff)) + riff)
PY
cp "$shared"/data/speech/tts.wav "$out/wav/"

# HDF5: a packed two-clip corpus and MOSEI-layout .csd streams, written by the project.
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin" corpus synth --out "$tmp/beat" --clips 2 --seed 1 > /dev/null
"$bin" corpus pack "$tmp/beat" --out "$out/hdf5_corpus/two_clips.h5" > /dev/null
"$bin" affect synth-mosei "$tmp/mosei" --segments 6 --videos 2 > /dev/null
cp "$tmp"/mosei/*.csd "$out/csd/"
du -sh "$out"/* | sed "s|$out/||"
