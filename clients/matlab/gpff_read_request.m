function req = gpff_read_request(file)
%GPFF_READ_REQUEST  Read a trial request (.mat) written by `gpff campaign next`.
%   req = gpff_read_request(file) loads the MAT file and checks the fields the
%   real-time target needs. All signals are returned in SI units:
%     req.request_id   char    the id the measurement must echo
%     req.campaign_id  char    the issuing campaign ('' if the file names none)
%     req.position     1 x d   operating position, m
%     req.reference    N x n_axes   reference r(t) relative to the position, m
%     req.feedforward  N x n_axes   feedforward f(t) to apply, N
%     req.ts           scalar  sampling time, s
%     req.n_samples    N
%     req.axes         1 x n_axes cell of axis names ({} if the request names none)
%   Sample k (1-based) of a signal belongs to time (k-1)*ts.
%   Runs in MATLAB (R2016b or later) and GNU Octave (7 or later); no toolbox needed.

  if ~ischar(file) || exist(file, 'file') ~= 2
    error('gpff:request', 'gpff_read_request: no request file %s (give the path `gpff campaign next` printed)', ...
          char(file));
  end
  s = load(file);  % one variable per field (MAT level 5, as gpff writes it)
  need = {'kind', 'format_version', 'request_id', 'ts', 'n_samples', 'signal_shape', 'position', ...
          'reference', 'feedforward', 'position_unit', 'reference_unit', 'feedforward_unit'};
  missing = need(~isfield(s, need));
  if ~isempty(missing)
    error('gpff:request', '%s: field(s) %s missing; this is not a complete gpff trial request (write it again with gpff campaign next)', ...
          file, strjoin(missing, ', '));
  end
  if ~strcmp(field_text(s, 'kind', file), 'gpff-trial-request')
    error('gpff:request', '%s: kind is ''%s'', not ''gpff-trial-request''', file, field_text(s, 'kind', file));
  end
  if ~isequal(double(s.format_version), 1)
    error('gpff:request', '%s: format_version %g is not supported (this client reads version 1); update clients/matlab', ...
          file, double(s.format_version(1)));
  end
  req.request_id = field_text(s, 'request_id', file);
  req.campaign_id = '';
  if isfield(s, 'campaign_id')
    req.campaign_id = field_text(s, 'campaign_id', file);
  end
  req.ts = number(s, 'ts', file);
  req.n_samples = number(s, 'n_samples', file);
  shape = double(s.signal_shape(:))';
  if ~any(numel(shape) == [1 2]) || shape(1) ~= req.n_samples
    error('gpff:request', '%s: signal_shape [%s] does not fit n_samples = %d (write the request again)', ...
          file, num2str(shape), req.n_samples);
  end
  n_axes = 1;
  if numel(shape) == 2
    n_axes = shape(2);
  end
  req.axes = {};
  if isfield(s, 'axes')
    req.axes = strtrim(strsplit(field_text(s, 'axes', file), ','));
  end
  req.position = double(s.position(:))' * unit_factor(field_text(s, 'position_unit', file), 'length', file);
  req.reference = signal(s, 'reference', req.n_samples, n_axes, file) ...
                  * unit_factor(field_text(s, 'reference_unit', file), 'length', file);
  req.feedforward = signal(s, 'feedforward', req.n_samples, n_axes, file) ...
                    * unit_factor(field_text(s, 'feedforward_unit', file), 'force', file);
end

function t = field_text(s, key, file)
  t = s.(key);
  if ~ischar(t)
    error('gpff:request', '%s: field %s must be text (a char array)', file, key);
  end
  t = strtrim(t(:)');
end

function v = number(s, key, file)
  v = double(s.(key));
  if ~isscalar(v) || ~isfinite(v) || v <= 0
    error('gpff:request', '%s: field %s must be one positive finite number', file, key);
  end
end

function x = signal(s, key, n, n_axes, file)
  x = double(s.(key));
  if n_axes == 1
    x = x(:);  % a single-axis signal may be a row or a column
  end
  if ~isequal(size(x), [n n_axes]) || ~all(isfinite(x(:)))
    error('gpff:request', '%s: %s must be %d x %d finite numbers, got %s (write the request again)', ...
          file, key, n, n_axes, mat2str(size(x)));
  end
end

function k = unit_factor(u, quantity, file)
%UNIT_FACTOR  Factor to SI of a whitelisted unit (the units gpff.signals_io accepts, ASCII spellings).
  switch quantity
    case 'length'
      names = {'m', 'mm', 'um', 'nm'}; factors = [1 1e-3 1e-6 1e-9];
    otherwise
      names = {'N', 'mN', 'kN'}; factors = [1 1e-3 1e3];
  end
  i = find(strcmp(u, names), 1);
  if isempty(i)
    error('gpff:request', '%s: unknown %s unit ''%s'' (known: %s)', file, quantity, u, strjoin(names, ', '));
  end
  k = factors(i);
end
