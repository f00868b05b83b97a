function hdrvdp_ref(list, ppd, refdir)
% Dev-only driver of bench/panel/hdrvdp_compare.sh: runs the reference HDR-VDP (on the Octave
% path set up by hdrvdp_env.sh) on each "test.png reference.png" line of LIST and writes, for
% pair i, REFDIR/pmap_<i>.f32 (P_map, little-endian float32, row-major) and a line
% "i Q P_det seconds" to REFDIR/ref.tsv: the layout of tmqa-hdrvdp's hdrvdp_pairs example.
pkg load image
fid = fopen(list); C = textscan(fid, '%s %s'); fclose(fid);
out = fopen(fullfile(refdir, 'ref.tsv'), 'w');
for i = 1:numel(C{1})
  T = double(imread(C{1}{i})) / 255; R = double(imread(C{2}{i})) / 255;
  T = T(:, :, 1:3); R = R(:, :, 1:3);
  tic; res = hdrvdp(T, R, 'sRGB-display', ppd); t = toc;
  f = fopen(sprintf('%s/pmap_%d.f32', refdir, i), 'w'); fwrite(f, res.P_map', 'single'); fclose(f);
  fprintf(out, '%d %.17g %.17g %.6f\n', i, res.Q, res.P_det, t);
  fflush(out);
end
fclose(out);
end
