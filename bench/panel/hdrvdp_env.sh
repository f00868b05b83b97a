# Dev-only, sourced by hdrvdp_compare.sh and hdrvdp_golden.sh: sets up the reference HDR-VDP
# 2.2.2 (MATLAB code, fetched outside the repo) to run under GNU Octave, and defines
# `hdrvdp_octave CODE`, which runs Octave code with the reference on its path.
#
# HDRVDP_DIR the release (default /tmp/ref/Metrics/hdrvdp-2.2.2: github.com/mtntruong/LRT-HDR,
#            folder Metrics/hdrvdp-2.2.2, with its bundled matlabPyrTools_1.4_fixed).
# WORK       scratch folder (default /tmp/hdrvdp-compare): compiled MEX files and shims.
# Needs octave, octave-image (imresize, padarray) and mkoctfile (liboctave-dev).
#
# Octave-vs-MATLAB differences this handles, all outside the repo, in $WORK/shim:
# - ifft2.m: Octave 7's ifft2 has no 'symmetric' flag (fast_conv_fft.m passes it); the shim
#   takes the real part, which is what 'symmetric' gives for these conjugate-symmetric spectra
#   (they differ by rounding only).
# - matrix.h: the pyramid's MEX sources (corrDn, upConv, pointOp) include MATLAB's matrix.h;
#   Octave's mex.h declares it all. The MEX files are compiled with mkoctfile --mex.
# - imresize is the image package's: the same bicubic antialiased kernel as MATLAB's, but
#   without MATLAB's normalisation of each pixel's weights (tmqa-hdrvdp follows MATLAB).
HDRVDP_DIR=${HDRVDP_DIR:-/tmp/ref/Metrics/hdrvdp-2.2.2}
WORK=${WORK:-/tmp/hdrvdp-compare}
PYR="$HDRVDP_DIR/matlabPyrTools_1.4_fixed"
BENCH_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
[ -f "$HDRVDP_DIR/hdrvdp.m" ] || { echo "no hdrvdp.m in HDRVDP_DIR=$HDRVDP_DIR" >&2; exit 2; }
mkdir -p "$WORK/mex" "$WORK/shim"
echo '#include "mex.h"' > "$WORK/shim/matrix.h"
cat > "$WORK/shim/ifft2.m" <<'M'
function Y = ifft2(A, m, n, varargin)
% Octave's ifft2 lacks MATLAB's 'symmetric' flag: take the real part instead.
if nargin < 3, Y = builtin('ifft2', A); else, Y = builtin('ifft2', A, m, n); end
if numel(varargin) > 0 && strcmpi(varargin{1}, 'symmetric'), Y = real(Y); end
end
M
for f in corrDn upConv pointOp; do
  [ -f "$WORK/mex/$f.mex" ] || (cd "$PYR/MEX" && mkoctfile --mex -O2 -I"$WORK/shim" \
      -o "$WORK/mex/$f.mex" $f.c convolve.c edges.c wrap.c >/dev/null)
done

# The MEX files must come before the pyramid's .m fallbacks, the shims before the built-ins.
hdrvdp_octave() {
  octave-cli -q --no-gui --eval "addpath('$HDRVDP_DIR'); addpath('$PYR'); addpath('$WORK/mex'); \
    addpath('$WORK/shim'); addpath('$BENCH_DIR'); warning('off', 'all'); $1" 2>&1 \
    | grep -v '^warning\|^ \|^$\|execution_exception' || true
}
