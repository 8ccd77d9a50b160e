function [theta, variance] = gpff_theta(model, P)
%GPFF_THETA  θ(p) of a JSON export and, if asked, its posterior variance.
%   theta = gpff_theta(model, P) evaluates the posterior mean of every
%   learned parameter at the positions P (n x d, m; one row per position),
%   model being what gpff_load_export returned. theta is n x nθ, column l
%   in the unit of basis column l (model.terms{l}.unit, e.g. kg, kg s^2).
%   [theta, variance] = gpff_theta(model, P) also gives the posterior
%   variance n x nθ (unit^2). From docs/deployment.md (the article's
%   eq. 15-16, repeated estimates reduced to their means):
%       theta_l(x)    = mu_l + sum_i k_l(x, U_i) alpha_i
%       variance_l(x) = max(0, k_l(x, x) - |v|^2),  v = L \ [k_l(x, U_i)]_i
%   Positions are used as given: clamp them into [model.lower, model.upper]
%   first if they may leave the domain (the model is not meant to extrapolate).
%   Every kernel node type of the export is implemented below.

  d = numel(model.lower);
  if size(P, 2) ~= d && numel(P) == d
    P = P(:)';  % one position given as a column
  end
  if size(P, 2) ~= d || ~all(isfinite(P(:)))
    error('gpff:theta', 'gpff_theta: positions must be finite, n x %d (m), got %s', d, mat2str(size(P)));
  end
  n = size(P, 1);
  np = numel(model.params);
  theta = zeros(n, np);
  variance = zeros(n, np);
  for l = 1:np
    p = model.params{l};
    Ks = kcross(p.kernel, P, p.U);              % n x n_u
    theta(:, l) = p.mean + Ks * p.alpha;
    if nargout > 1
      V = p.L \ Ks';                            % L is lower triangular: a triangular solve
      variance(:, l) = max(0, kvar(p.kernel, P) - sum(V .^ 2, 1)');
    end
  end
end

function K = kcross(node, X, Y)
%KCROSS  k(x, y) for the rows of X (n x k) and Y (m x k): n x m.
  switch node.type
    case 'constant'
      K = node.value * ones(size(X, 1), size(Y, 1));
    case 'rbf'
      K = exp(-0.5 * scaled_sq(X, Y, node.length_scale));
    case 'matern'
      r = sqrt(scaled_sq(X, Y, node.length_scale));
      switch node.nu
        case 0.5, K = exp(-r);
        case 1.5, r = sqrt(3) * r; K = (1 + r) .* exp(-r);
        case 2.5, r = sqrt(5) * r; K = (1 + r + r .^ 2 / 3) .* exp(-r);
        otherwise, error('gpff:theta', 'matern nu = %g has no closed form; the export allows 0.5, 1.5, 2.5', node.nu);
      end
    case 'periodic'
      s = sin(pi / node.periodicity * sqrt(scaled_sq(X, Y, 1)));
      K = exp(-2 * (s / node.length_scale) .^ 2);
    case 'rational_quadratic'
      K = (1 + scaled_sq(X, Y, 1) / (2 * node.alpha * node.length_scale ^ 2)) .^ (-node.alpha);
    case 'dot_product'
      K = X * Y' + node.sigma_0 ^ 2;
    case 'exponentiation'
      K = kcross(node.kernel, X, Y) .^ node.exponent;
    case 'sum'
      K = kcross(child(node.terms, 1), X, Y);
      for i = 2:numel(node.terms), K = K + kcross(child(node.terms, i), X, Y); end
    case 'product'
      K = kcross(child(node.factors, 1), X, Y);
      for i = 2:numel(node.factors), K = K .* kcross(child(node.factors, i), X, Y); end
    case 'on_axes'
      a = node.axes(:)' + 1;  % the export counts axes from 0
      K = kcross(node.kernel, X(:, a), Y(:, a));
    case 'folded'
      K = kcross(node.kernel, fold(node, X), fold(node, Y));
    case 'reflective'
      b = node.kernel; RY = reflect(node, Y);
      if node.base_invariant  % stationary base: k(x, y) + k(x, Ry)
        K = kcross(b, X, Y) + kcross(b, X, RY);
      else
        RX = reflect(node, X);
        K = 0.5 * (kcross(b, X, Y) + kcross(b, X, RY) + kcross(b, RX, Y) + kcross(b, RX, RY));
      end
      if node.normalized
        K = K .* (reflective_weight(node, X) * reflective_weight(node, Y)');
      end
    otherwise
      error('gpff:theta', 'unknown kernel node type ''%s'': update clients/matlab to the gpff that exported it', node.type);
  end
end

function v = kvar(node, X)
%KVAR  The prior variance k(x, x) for the rows of X: n x 1.
  n = size(X, 1);
  switch node.type
    case 'constant'
      v = node.value * ones(n, 1);
    case {'rbf', 'matern', 'periodic', 'rational_quadratic'}
      v = ones(n, 1);
    case 'dot_product'
      v = sum(X .^ 2, 2) + node.sigma_0 ^ 2;
    case 'exponentiation'
      v = kvar(node.kernel, X) .^ node.exponent;
    case 'sum'
      v = kvar(child(node.terms, 1), X);
      for i = 2:numel(node.terms), v = v + kvar(child(node.terms, i), X); end
    case 'product'
      v = kvar(child(node.factors, 1), X);
      for i = 2:numel(node.factors), v = v .* kvar(child(node.factors, i), X); end
    case 'on_axes'
      v = kvar(node.kernel, X(:, node.axes(:)' + 1));
    case 'folded'
      v = kvar(node.kernel, fold(node, X));
    case 'reflective'
      [a, s] = reflective_diag(node, X);
      v = s;
      if node.normalized, v = s .* weight(a, s) .^ 2; end
    otherwise
      error('gpff:theta', 'unknown kernel node type ''%s'': update clients/matlab to the gpff that exported it', node.type);
  end
end

function S = scaled_sq(X, Y, ell)
%SCALED_SQ  sum_i (x_i/l_i - y_i/l_i)^2: n x m (ell a number or one length scale per input column).
  ell = ell(:)';
  if isscalar(ell), ell = repmat(ell, 1, size(X, 2)); end
  S = zeros(size(X, 1), size(Y, 1));
  for i = 1:size(X, 2)
    S = S + (X(:, i) / ell(i) - Y(:, i)' / ell(i)) .^ 2;
  end
end

function c = child(list, i)
  if iscell(list), c = list{i}; else, c = list(i); end
end

function Z = reflect(node, X)
%REFLECT  (Rx)_a = 2 c_a - x_a on the node's axes.
  Z = X; a = node.axes(:)' + 1; c = node.center(:)';
  Z(:, a) = 2 * c - X(:, a);
end

function Z = fold(node, X)
%FOLD  (Fx)_a = c_a + |x_a - c_a| on the node's axes.
  Z = X; a = node.axes(:)' + 1; c = node.center(:)';
  Z(:, a) = c + abs(X(:, a) - c);
end

function [a, s] = reflective_diag(node, X)
%REFLECTIVE_DIAG  a = k_c(x, x) (symmetrised unless base_invariant) and s = a + k_c(x, Rx), n x 1.
  b = node.kernel; RX = reflect(node, X);
  a = kvar(b, X);
  if ~node.base_invariant, a = 0.5 * (a + kvar(b, RX)); end
  kx = zeros(size(X, 1), 1);
  for i = 1:size(X, 1), kx(i) = kcross(b, X(i, :), RX(i, :)); end
  s = a + kx;
end

function w = reflective_weight(node, X)
  [a, s] = reflective_diag(node, X);
  w = weight(a, s);
end

function w = weight(a, s)
%WEIGHT  w = sqrt(a / s), 0 where a or s <= 0.
  w = zeros(size(s)); ok = s > 0 & a > 0;
  w(ok) = sqrt(a(ok) ./ s(ok));
end
