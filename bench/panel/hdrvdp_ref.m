function hdrvdp_ref(list, ppd, outdir)
% Dev-only driver of bench/panel/hdrvdp_compare.sh: runs the reference HDR-VDP (on the
% Octave path set up by the script) on each "test.png reference.png" line of LIST, compares
% with tmqa-hdrvdp's outputs in OUTDIR (ours.tsv, pmap_<i>.f32) and writes OUTDIR/compare.tsv:
% i Q_ref Q_ours P_det_ref P_det_ours max|P_map diff| t_ref t_ours
pkg load image
fid = fopen(list); C = textscan(fid, '%s %s'); fclose(fid);
ours = dlmread(fullfile(outdir, 'ours.tsv'));
out = fopen(fullfile(outdir, 'compare.tsv'), 'w');
for i = 1:numel(C{1})
  T = double(imread(C{1}{i})) / 255; R = double(imread(C{2}{i})) / 255;
  T = T(:, :, 1:3); R = R(:, :, 1:3);
  tic; res = hdrvdp(T, R, 'sRGB-display', ppd); t = toc;
  f = fopen(sprintf('%s/pmap_%d.f32', outdir, i)); m = fread(f, Inf, 'single=>double'); fclose(f);
  m = reshape(m, size(T, 2), size(T, 1))';   % ours is row-major
  fprintf(out, '%d %.12g %.12g %.12g %.12g %.6g %.4f %.4f\n', i, res.Q, ours(i, 2), ...
          res.P_det, ours(i, 3), max(abs(m(:) - res.P_map(:))), t, ours(i, 4));
  fflush(out);
end
fclose(out);
end
