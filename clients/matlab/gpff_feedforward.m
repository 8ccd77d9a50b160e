function f = gpff_feedforward(model, P, D)
%GPFF_FEEDFORWARD  The feedforward f (N) of a JSON export for given reference derivatives.
%   f = gpff_feedforward(model, p, D) with model from gpff_load_export:
%     p  1 x d position (m) where θ is evaluated (frozen for the whole move),
%        or N x d, one position per sample (θ evaluated along the trajectory)
%     D  N x n_axes x (max_order+1): D(k, a, n+1) is the n-th time derivative
%        of reference axis a at sample k, m/s^n (gpff_derivatives computes it
%        from a sampled reference as gpff does); n_axes x (max_order+1) for
%        one sample
%     f  N x n_axes feedforward, N
%   As docs/deployment.md defines it (the article's eq. 5-7):
%     f_a = K_mfc,a * sum over columns l with axis_l = a of
%           psi_l(d^{n_l} r_{source_l} / dt^{n_l}) * theta_l(p)
%   psi_l is identity, sign or abs. Positions are used as given (see gpff_theta).

  m1 = model.max_order + 1;
  if ismatrix(D) && isequal(size(D), [model.n_axes, m1])
    D = reshape(D, [1, model.n_axes, m1]);  % one sample
  end
  N = size(D, 1);
  if size(D, 2) ~= model.n_axes || size(D, 3) ~= m1
    error('gpff:feedforward', 'gpff_feedforward: D must be N x %d x %d (samples x reference axes x derivative orders 0..%d), got %s', ...
          model.n_axes, m1, model.max_order, mat2str(size(D)));
  end
  if size(P, 1) ~= 1 && size(P, 1) ~= N
    error('gpff:feedforward', 'gpff_feedforward: give one position (1 x d) or one per sample (%d x d)', N);
  end
  theta = gpff_theta(model, P);       % 1 x nθ or N x nθ
  f = zeros(N, model.n_axes);
  for l = 1:numel(model.terms)
    t = model.terms{l};
    x = D(:, t.source_axis + 1, t.order + 1);
    switch t.psi
      case 'identity'
      case 'sign', x = sign(x);
      case 'abs', x = abs(x);
      otherwise, error('gpff:feedforward', 'unknown basis function ''%s'' (identity, sign, abs)', t.psi);
    end
    f(:, t.axis + 1) = f(:, t.axis + 1) + x .* theta(:, l);
  end
  f = f .* model.k_mfc;
end
