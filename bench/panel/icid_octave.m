% Runs the authors' iCID.m (iCID_Metric 1.00) on a list of image pairs under GNU Octave,
% for bench/panel/icid_compare.sh and the golden values of crates/tmqa-metric/tests/icid.rs.
%
%   octave --no-gui --quiet bench/panel/icid_octave.m ICID_REF LIST.csv OUT.csv [COMPAT]
%
% COMPAT: a folder put first on the path, bench/panel/octave_matlab_compat (MATLAB's
% real inverse FFT of a conjugate-symmetric spectrum; see its ifft2.m); without it iCID.m
% runs on Octave's own semantics.
% ICID_REF: the iCID_Metric folder. LIST.csv: header, then `pair,reference_png,distorted_png`
% with an optional 4th column of iCID.m options `Key=value;Key=value` (true/false for the
% logical ones). OUT.csv gets `pair,value,seconds` (seconds: the iCID call alone, images
% already read). Needs Octave's image package (fspecial, imfilter, padarray, mean2).
pkg load image
warning('off', 'all');
args = argv();
addpath(genpath(args{1}));
if numel(args) >= 4
  addpath(args{4});
end
in = fopen(args{2}, 'r');
out = fopen(args{3}, 'w');
fprintf(out, 'pair,value,seconds\n');
fgetl(in);
line = fgetl(in);
while ischar(line)
  if isempty(line)
    line = fgetl(in);
    continue;
  end
  f = strsplit(line, ',');
  opts = {};
  if numel(f) >= 4 && ~isempty(f{4})
    for kv = strsplit(f{4}, ';')
      p = strsplit(kv{1}, '=');
      v = p{2};
      if strcmp(v, 'true')
        v = true;
      elseif strcmp(v, 'false')
        v = false;
      end
      opts(end + 1 : end + 2) = {p{1}, v};
    end
  end
  A = imread(f{2});
  B = imread(f{3});
  t = tic;
  p = iCID(A, B, opts{:});
  s = toc(t);
  fprintf(out, '%s,%.17g,%.6f\n', f{1}, p, s);
  line = fgetl(in);
end
fclose(in);
fclose(out);
