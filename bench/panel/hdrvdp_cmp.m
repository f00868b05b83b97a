function hdrvdp_cmp(refdir, oursdir, out_tsv)
% Dev-only (bench/panel/hdrvdp_compare.sh): per pair, the reference's and tmqa-hdrvdp's Q and
% P_det, the largest |P_map difference|, the fraction of pixels that differ by more than 1e-3,
% and both times: "i Q_ref Q_ours P_det_ref P_det_ours max_dmap frac_over_1e-3 t_ref t_ours".
ref = dlmread(fullfile(refdir, 'ref.tsv')); ours = dlmread(fullfile(oursdir, 'ours.tsv'));
out = fopen(out_tsv, 'w');
for i = 1:rows(ref)
  a = readmap(sprintf('%s/pmap_%d.f32', refdir, i)); b = readmap(sprintf('%s/pmap_%d.f32', oursdir, i));
  d = abs(a - b);
  fprintf(out, '%d %.17g %.17g %.17g %.17g %.6g %.6g %.4f %.4f\n', i, ref(i, 2), ours(i, 2), ...
          ref(i, 3), ours(i, 3), max(d), mean(d > 1e-3), ref(i, 4), ours(i, 4));
end
fclose(out);
end

function m = readmap(path)
f = fopen(path); m = fread(f, Inf, 'single=>double'); fclose(f);
end
