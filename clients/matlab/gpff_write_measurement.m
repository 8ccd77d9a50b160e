function gpff_write_measurement(file, request, err, ts, unit)
%GPFF_WRITE_MEASUREMENT  Write a measurement (.mat) that `gpff campaign ingest` accepts.
%   gpff_write_measurement(file, request, err) answers the request struct
%   returned by gpff_read_request: err is the measured servo error in m,
%   N x 1 (one axis; a row is accepted too) or N x n_axes as requested,
%   sampled at the request's ts.
%   gpff_write_measurement(file, request_id, err, ts) gives the request id
%   (char) and the sampling time ts (s) directly instead.
%   gpff_write_measurement(..., ts, unit) stores the error in unit 'm',
%   'mm', 'um' or 'nm' (default 'm'); err is always given in m and scaled.
%   It must be the campaign's configured error_unit if that is set. Pass
%   ts = [] to take it from the request struct.
%
%   The file holds one variable per field (request_id, ts, error, unit and,
%   from a request struct, campaign_id), saved with save -v7 (MAT level 5,
%   which gpff reads with scipy.io; -v7.3 is not supported). It is written
%   to a temporary file first and renamed, so a watcher never sees half a file.

  if nargin < 4, ts = []; end
  if nargin < 5 || isempty(unit), unit = 'm'; end
  factors = struct('m', 1, 'mm', 1e-3, 'um', 1e-6, 'nm', 1e-9);
  if ~ischar(unit) || ~isfield(factors, unit)
    error('gpff:measurement', 'gpff_write_measurement: unit must be ''m'', ''mm'', ''um'' or ''nm'', got %s', ...
          mat2str(unit));
  end
  s = struct();
  if isstruct(request)
    s.request_id = request.request_id;
    shape = [request.n_samples, max(1, size(request.reference, 2))];
    if ~isempty(request.campaign_id)
      s.campaign_id = request.campaign_id;
    end
    if isempty(ts), ts = request.ts; end
  else
    s.request_id = request;
    shape = [];
  end
  if ~ischar(s.request_id) || isempty(regexp(s.request_id, '^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$', 'once'))
    error('gpff:measurement', 'gpff_write_measurement: request_id must be the request''s id (letters, digits, . _ -)');
  end
  if ~isnumeric(ts) || ~isscalar(ts) || ~isfinite(ts) || ts <= 0
    error('gpff:measurement', 'gpff_write_measurement: ts must be the sampling time in s (one positive number)');
  end
  e = double(err);
  if isvector(e)
    e = e(:);  % one axis: N x 1
  end
  if ~isempty(shape) && ~isequal(size(e), shape)
    error('gpff:measurement', 'gpff_write_measurement: err is %s but request %s asks for %d x %d (N samples x axes)', ...
          mat2str(size(e)), s.request_id, shape(1), shape(2));
  end
  if isempty(e) || ~isreal(e) || ~all(isfinite(e(:)))
    error('gpff:measurement', 'gpff_write_measurement: err must hold real, finite numbers (m)');
  end
  s.ts = double(ts);
  s.error = e / factors.(unit);
  s.unit = unit;
  [folder, name] = fileparts(file);
  tmp = fullfile(folder, [name '.writing.mat']);
  save(tmp, '-struct', 's', '-v7');
  [ok, msg] = movefile(tmp, file, 'f');
  if ~ok
    error('gpff:measurement', 'gpff_write_measurement: cannot rename %s to %s (%s)', tmp, file, msg);
  end
end
