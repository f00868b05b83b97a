function hdrvdp_golden(outdir, pairs)
% Dev-only: writes the golden values of crates/tmqa-hdrvdp/tests/golden/ from the reference
% HDR-VDP 2.2.2 under Octave (path set up as bench/panel/hdrvdp_compare.sh does; see
% crates/tmqa-hdrvdp/tests/golden/README.md for the exact command).
% PAIRS: cell array of {name, test_png, reference_png, row0, col0, rows, cols, ppd}; each pair is
% cropped (1-based row0/col0) and saved as OUTDIR/<name>_test.png and <name>_ref.png, plus two
% procedural pairs made here. Writes OUTDIR/values.json.
pkg load image
[xx, yy] = meshgrid(0:111, 0:95);
base = 0.5 + 0.35 * sin(xx / 5) .* cos(yy / 7) + 0.1 * (mod(xx .* 7 + yy .* 13, 17) / 17 - 0.5);
ref = cat(3, base, 0.8 * base + 0.1, 1 - 0.6 * base);
noise = 0.04 * (mod(xx .* 31 + yy .* 57 + xx .* yy, 23) / 22 - 0.5);
tst = ref + repmat(noise, [1 1 3]);
tst(30:60, 40:80, :) = tst(30:60, 40:80, :) * 0.9;
imwrite(uint8(round(255 * clamp(ref, 0, 1))), fullfile(outdir, 'synthetic_ref.png'));
imwrite(uint8(round(255 * clamp(tst, 0, 1))), fullfile(outdir, 'synthetic_test.png'));
% identical images: Q must be 100 and P_det 0
imwrite(uint8(round(255 * clamp(ref, 0, 1))), fullfile(outdir, 'same_test.png'));
% a faint local bump on a dark version: near-threshold, low luminance (rods matter)
dark = 0.15 * ref;
bump = dark + 0.012 * repmat(exp(-((xx - 56).^2 + (yy - 48).^2) / 150), [1 1 3]);
imwrite(uint8(round(255 * clamp(dark, 0, 1))), fullfile(outdir, 'faint_ref.png'));
imwrite(uint8(round(255 * clamp(bump, 0, 1))), fullfile(outdir, 'faint_test.png'));
list = [{{'synthetic', '', '', 0, 0, 0, 0, 30}, {'same', '', 'synthetic_ref.png', 0, 0, 0, 0, 38.61238790594677}, ...
         {'faint', '', '', 0, 0, 0, 0, 38.61238790594677}}, pairs];
step = 8;
js = fopen(fullfile(outdir, 'values.json'), 'w');
fprintf(js, '{\n  "reference": "HDR-VDP %g (hdrvdp.m of hdrvdp-2.2.2) under GNU Octave %s, color encoding sRGB-display",\n', hdrvdp_version(), version());
fprintf(js, '  "p_map_grid": "P_map at rows 0, %d, 2*%d, ... and columns 0, %d, ... (0-based), row-major",\n  "pairs": [\n', step, step, step);
for i = 1:numel(list)
  p = list{i}; name = p{1};
  tname = [name '_test.png']; rname = [name '_ref.png'];
  if ~isempty(p{2})
    T = imread(p{2}); R = imread(p{3});
    rr = p{4}:(p{4} + p{6} - 1); cc = p{5}:(p{5} + p{7} - 1);
    imwrite(T(rr, cc, 1:3), fullfile(outdir, tname)); imwrite(R(rr, cc, 1:3), fullfile(outdir, rname));
  elseif ~isempty(p{3})
    rname = p{3};
  end
  T = double(imread(fullfile(outdir, tname))) / 255; R = double(imread(fullfile(outdir, rname))) / 255;
  res = hdrvdp(T, R, 'sRGB-display', p{8});
  g = res.P_map(1:step:end, 1:step:end)';   % transposed: row-major when read column-major
  fprintf(js, '    {"name": "%s", "test": "%s", "reference": "%s", "pixels_per_degree": %.17g,\n', name, tname, rname, p{8});
  fprintf(js, '     "width": %d, "height": %d, "q": %.17g, "p_det": %.17g, "p_map_mean": %.17g,\n', size(T, 2), size(T, 1), res.Q, res.P_det, mean(res.P_map(:)));
  fprintf(js, '     "p_map_grid": [%s]}', strjoin(arrayfun(@(v) sprintf('%.9g', v), g(:)', 'UniformOutput', false), ', '));
  if i < numel(list), fprintf(js, ',\n'); else, fprintf(js, '\n'); end
end
fprintf(js, '  ]\n}\n');
fclose(js);
end
