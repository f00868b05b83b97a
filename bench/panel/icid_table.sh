#!/usr/bin/env bash
# Writes the chromatic LAB2000HL lookup table that tmqa's iCID embeds
# (crates/tmqa-metric/data/lab2000hl_ab.f32le) from the authors' iCID_Metric 1.00 code:
# ColorSpaceTransformations/LAB2000HL.mat, variable RegularGrid (257 x 257 x 2, a* and b* of
# LAB2000HL on the integer CIELAB grid a*, b* = -128..128; rows are b*, columns a*).
# Written as little-endian f32, channel-major, then b*, then a* fastest.
# The lightness table of the same file is not embedded: it is the integral of 1/S_L of
# CIEDE2000, which tmqa computes (agreement with the file to 7e-10).
# Usage: ICID_REF=/path/to/iCID_Metric bench/panel/icid_table.sh
set -euo pipefail
: "${ICID_REF:?set ICID_REF to the iCID_Metric folder (Netflix/vmaf matlab/cid_icid/iCID/iCID_Metric)}"
out="$(cd "$(dirname "$0")/../.." && pwd)/crates/tmqa-metric/data/lab2000hl_ab.f32le"
octave --no-gui --quiet --eval "
  S = load('$ICID_REF/ColorSpaceTransformations/LAB2000HL.mat', 'RegularGrid', 'RegularGridInit');
  G = S.RegularGridInit;
  assert(isequal(G(1, :, 1), -128:128) && isequal(G(:, 1, 2)', -128:128));
  f = fopen('$out', 'w');
  fwrite(f, permute(S.RegularGrid, [2 1 3]), 'single', 0, 'ieee-le');
  fclose(f);" 2>&1 | grep -v 'X11\|GUI features' || true
ls -l "$out"
