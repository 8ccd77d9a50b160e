function D = gpff_derivatives(r, ts, max_order)
%GPFF_DERIVATIVES  Time derivatives of a sampled reference, as gpff takes them.
%   D = gpff_derivatives(r, ts, max_order): r is N x n_axes in m (a vector for
%   one axis), ts the sampling time (s); D is N x n_axes x (max_order+1) with
%   D(:, a, n+1) the n-th derivative of axis a in m/s^n: n backward
%   differences (1 - z^-1)/ts, advanced floor(n/2) samples, the signal held at
%   its first value before the move and its last value after it (gpff.basis).
%   Pass it to gpff_feedforward; max_order is model.max_order.

  if isvector(r), r = r(:); end
  [N, n_axes] = size(r);
  D = zeros(N, n_axes, max_order + 1);
  for n = 0:max_order
    lead = floor(n / 2); lag = n - lead;
    padded = [repmat(r(1, :), lag, 1); r; repmat(r(end, :), lead, 1)];
    D(:, :, n + 1) = diff(padded, n, 1) / ts ^ n;
  end
end
