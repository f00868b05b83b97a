% MATLAB semantics for iCID.m under Octave (bench/panel/icid_octave.m puts this folder first
% on the path). FilterImageCSF.m filters real images with real, even CSFs, so the inverse
% transform is real up to rounding. MATLAB's ifft2 returns it real (or with an imaginary
% part that MATLAB's relational operators ignore: they compare real parts). Octave's ifft2
% keeps a ~1e-17 imaginary part and Octave compares complex numbers by modulus, so
% LAB2LAB2000HL.m's clipping turns a* = -130 into +128 and colorspace.m takes the complex
% cube root of negative Y: on the render pairs iCID comes out 0.7 to 50 times MATLAB's value
% (bench/panel/icid_results.md).
% Dropping an imaginary part this small gives back the real computation.
function Y = ifft2(varargin)
  Y = builtin('ifft2', varargin{:});
  if iscomplex(Y) && max(abs(imag(Y(:)))) <= 1e-9 * max(abs(real(Y(:))))
    Y = real(Y);
  end
end
