#!/usr/bin/env bash
# Writes the seed corpora of the fuzz targets into DIR/<target>/ (default build-fuzz/seeds):
# small files from ../shared/data (read at run time, never copied into the project: their
# licences differ), the project's own scenes and configuration, the committed seeds in
# fuzz/seeds/, the protocol examples of ../shared/KONDO.md, and a few tiny generated images.
# Missing shared data only means fewer seeds.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-build-fuzz/seeds}
DATA=${MEALASSIST_SHARED_DATA:-../shared/data}
rm -rf "$OUT"
for t in image pts dataset_csv dataset_xml calibration run_config scene ics rcb4 model; do
  mkdir -p "$OUT/fuzz_$t"
done

# Copies the files matching a glob (if any) into a corpus, at most `max` of them.
take() {  # take CORPUS MAX FILES...
  local dir=$1 max=$2 n=0
  shift 2
  for f in "$@"; do
    [ -f "$f" ] || continue
    cp "$f" "$OUT/$dir/$(basename "$f")"
    n=$((n + 1))
    [ "$n" -ge "$max" ] && break
  done
  return 0
}
# Writes bytes given as hex ("81 3A 4C") into a corpus file.
hex() {  # hex CORPUS NAME HEX...
  local dir=$1 name=$2
  shift 2
  local esc=""
  for b in "$@"; do esc+="\\x$b"; done
  printf "$esc" >"$OUT/$dir/$name"
}

# ---- images: small JPEGs, a truncated one, tiny BMP / PGM / PPM (and PNG with python3)
take fuzz_image 2 "$DATA"/opencv_stereo_chessboard/left04.jpg "$DATA"/helen_mouth_open_fantopop/data/images/00004_0.jpg
for f in "$DATA"/opencv_stereo_chessboard/left04.jpg; do
  [ -f "$f" ] && head -c 3000 "$f" >"$OUT/fuzz_image/truncated.jpg"
done
printf 'P5\n4 2\n255\n\x00\x40\x80\xff\x10\x20\x30\x40' >"$OUT/fuzz_image/tiny.pgm"
printf 'P6\n2 2\n255\n\xff\x00\x00\x00\xff\x00\x00\x00\xff\x80\x80\x80' >"$OUT/fuzz_image/tiny.ppm"
printf 'P2\n2 2\n15\n0 5\n10 15\n' >"$OUT/fuzz_image/tiny_ascii.pgm"
# 2x2 24-bit BMP: 54-byte header, rows padded to 4 bytes.
printf 'BM\x46\x00\x00\x00\x00\x00\x00\x00\x36\x00\x00\x00\x28\x00\x00\x00\x02\x00\x00\x00\x02\x00\x00\x00\x01\x00\x18\x00\x00\x00\x00\x00\x10\x00\x00\x00\x13\x0b\x00\x00\x13\x0b\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\xff\x00\x00\x00\xff\x00\x00\x00\x00\x00\xff\xff\xff\xff\x00\x00' >"$OUT/fuzz_image/tiny.bmp"
if command -v python3 >/dev/null 2>&1; then
  python3 - "$OUT/fuzz_image" <<'PY'
import struct, sys, zlib
def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xffffffff)
def png(path, w, h, colour, rows):
    raw = b"".join(b"\x00" + r for r in rows)
    ihdr = struct.pack(">IIBBBBB", w, h, 8, colour, 0, 0, 0)
    open(path, "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
png(sys.argv[1] + "/tiny_rgb.png", 3, 2, 2, [bytes([255, 0, 0, 0, 255, 0, 0, 0, 255])] * 2)
png(sys.argv[1] + "/tiny_gray.png", 4, 4, 0, [bytes([0, 85, 170, 255])] * 4)
png(sys.argv[1] + "/tiny_rgba.png", 2, 2, 6, [bytes([1, 2, 3, 255, 4, 5, 6, 0])] * 2)
PY
fi

# ---- .pts (300-W), CSV (mouth-open), imglab XML (dlib)
take fuzz_pts 4 "$DATA"/lfpw_300w_sample_superviseddescent/*.pts
take fuzz_pts 2 "$DATA"/afw_300w/images_and_pts/*.pts
printf '0 0\n1 1\n' >"$OUT/fuzz_pts/short.pts"
csv="$DATA"/helen_mouth_open_fantopop/data/annotations.csv
if [ -f "$csv" ]; then
  head -n 6 "$csv" >"$OUT/fuzz_dataset_csv/head5.csv"
  { head -n 1 "$csv"; sed -n '200,202p' "$csv"; } >"$OUT/fuzz_dataset_csv/rows.csv"
fi
printf 'filename,smile,mouth_open,points,labeled\nx.jpg,0,1,"1, 2",1\n' >"$OUT/fuzz_dataset_csv/short.csv"
take fuzz_dataset_xml 2 "$DATA"/dlib_examples_faces/training.xml "$DATA"/dlib_examples_faces/testing.xml
for f in "$DATA"/dlib_examples_faces/training_with_face_landmarks.xml; do
  [ -f "$f" ] && head -c 6000 "$f" >"$OUT/fuzz_dataset_xml/landmarks_head.xml"
done

# ---- calibration (YAML; OpenCV's own sample files too), run configuration, scenes
take fuzz_calibration 4 fuzz/seeds/calibration/*.yml "$DATA"/opencv_stereo_chessboard/*.yml
take fuzz_run_config 1 config/mealassist.toml
printf '[controller]\npause_s = 1.5\n[servo]\nport = "sim"\n' >"$OUT/fuzz_run_config/small.toml"
take fuzz_scene 20 scenes/*.scene

# ---- ICS 3.5 replies (KONDO.md 1.9): selector byte (decoder | sub << 3 | baud << 6), id, reply
hex fuzz_ics pos_id1 00 01 01 3A 4C          # position reply ID1 at 7500
hex fuzz_ics pos_id0_quirk 00 00 80 3A 4C    # ID0 at 115200 answers 0x80
hex fuzz_ics read_stretch 01 01 21 01 1E     # stretch of ID1 = 30
hex fuzz_ics read_speed 09 0A 21 02 64
hex fuzz_ics read_pos36 02 01 21 05 3A 4C
hex fuzz_ics write_speed 0C 0A 4A 02 64      # speed ID10 := 100
hex fuzz_ics id_reply 05 00 F4               # ID 20
eeprom="03 00 20 00"
for i in $(seq 1 64); do eeprom+=" 0$(printf '%X' $((i % 16)))"; done
hex fuzz_ics eeprom $eeprom

# ---- RCB-4 replies (KONDO.md 2.9): selector byte (decoder), argument, reply
hex fuzz_rcb4 packet_ack 00 00 04 FE 06 08
hex fuzz_rcb4 ack 01 FE 04 FE 06 08
hex fuzz_rcb4 nak 01 FE 04 FE 15 17
hex fuzz_rcb4 read2 02 02 05 00 4C 1D 6E
hex fuzz_rcb4 position 03 00 05 00 4C 1D 6E
version="04 00 23 FD"
for c in 52 43 42 34 20 56 65 72 20 32 2E 30; do version+=" $c"; done
for i in $(seq 13 32); do version+=" 20"; done
hex fuzz_rcb4 version $version 00

# ---- alignment model: the header and first stages of the built-in one
model=src/vision/models/face_align.bin
if [ -f "$model" ]; then
  head -c 4096 "$model" >"$OUT/fuzz_model/head4k.bin"
  head -c 64 "$model" >"$OUT/fuzz_model/head64.bin"
fi
for d in "$OUT"/*/; do printf '%s %s\n' "$(basename "$d")" "$(ls "$d" | wc -l)"; done >"$OUT/counts.txt"
