function [model, canonical] = gpff_load_export(file, check_hash)
%GPFF_LOAD_EXPORT  Read a JSON export written by `gpff campaign export DIR --format json`.
%   model = gpff_load_export(file) reads the document (schema
%   'gpff-feedforward-model', schema_version 1; any other is refused) and
%   verifies its content_sha256: the SHA-256 of the document without that
%   field in Python's canonical form json.dumps(doc, sort_keys=True,
%   separators=(',', ':'), ensure_ascii=True) (docs/deployment.md). A file
%   edited or damaged after export is refused.
%   [model, canonical] = gpff_load_export(file) also returns the canonical
%   text the hash is taken over (to compare with gpff.export.canonical_bytes).
%   model = gpff_load_export(file, false) skips the hash check (the check takes
%   about 3 s in Octave for a model of 100 training positions).
%
%   The returned struct holds the decoded document (model.doc) and, ready
%   for gpff_theta and gpff_feedforward, in SI units:
%     model.lower, model.upper   1 x d     domain, m
%     model.params{l}            struct    kernel (node tree), U (n_u x d, m),
%                                          alpha (n_u x 1), L (n_u x n_u), mean
%     model.terms{l}             struct    basis column l: axis, source_axis, order, psi (its function), unit
%     model.n_axes, model.max_order, model.k_mfc (1 x n_axes), model.ts (s, [] if null)
%     model.campaign_id, model.content_sha256
%   Runs in MATLAB (R2016b or later) and GNU Octave (7 or later); no toolbox needed.

  if nargin < 2, check_hash = true; end
  canonical = '';
  fid = fopen(file, 'r');
  if fid < 0
    error('gpff:export', 'gpff_load_export: cannot open %s (export it with gpff campaign export DIR --format json --out FILE)', file);
  end
  bytes = fread(fid, Inf, '*uint8')';
  fclose(fid);
  if exist('OCTAVE_VERSION', 'builtin')
    doc = jsondecode(char(bytes));          % Octave: char holds the UTF-8 bytes
  else
    doc = jsondecode(native2unicode(bytes, 'UTF-8'));
  end
  if ~isstruct(doc) || ~isfield(doc, 'schema') || ~strcmp(doc.schema, 'gpff-feedforward-model')
    error('gpff:export', '%s is not a gpff feedforward export (its schema field is not ''gpff-feedforward-model'')', file);
  end
  if ~isfield(doc, 'schema_version') || ~isequal(doc.schema_version, 1)
    error('gpff:export', '%s has another schema_version than 1, the one this client reads; export the model again or update clients/matlab', file);
  end
  if check_hash
    canonical = canonical_json(char(bytes));
    actual = sha256_hex(canonical);
    if ~isfield(doc, 'content_sha256') || ~strcmp(doc.content_sha256, actual)
      error('gpff:export', '%s: content hash mismatch (its content hashes to %s...): it was edited or damaged after export; export the model again', ...
            file, actual(1:16));
    end
  end
  model.doc = doc;
  model.campaign_id = doc.campaign_id;
  model.content_sha256 = doc.content_sha256;
  model.lower = doc.domain.lower(:)';
  model.upper = doc.domain.upper(:)';
  d = numel(model.lower);
  model.ts = doc.ts;
  model.n_axes = doc.basis.n_axes;
  model.k_mfc = doc.k_mfc.values(:)';
  n = numel(doc.parameters);
  model.params = cell(1, n);
  model.terms = cell(1, n);
  for l = 1:n
    p = item(doc.parameters, l);
    U = reshape(p.training_positions, [], d);  % jsondecode gives n_u x d (a column for d = 1)
    model.params{l} = struct('kernel', p.kernel, 'U', U, 'alpha', p.alpha(:), ...
                             'L', reshape(p.cholesky, size(U, 1), size(U, 1)), 'mean', p.prior_mean);
    t = item(doc.basis.terms, l);
    names = fieldnames(t);  % jsondecode renames the field "function" (a keyword), to xFunction
    t.psi = t.(names{find(~cellfun('isempty', regexpi(names, 'function$')), 1)});
    model.terms{l} = t;
  end
  model.max_order = max(cellfun(@(t) t.order, model.terms));
end

function x = item(list, i)
%ITEM  Element i of a JSON array that jsondecode returned as a struct array or a cell array.
  if iscell(list), x = list{i}; else, x = list(i); end
end

% ------------------------------------------------------------------ the content hash
function out = canonical_json(txt)
%CANONICAL_JSON  The document without content_sha256, as Python's json.dumps(sort_keys=True,
%   separators=(',', ':'), ensure_ascii=True): tokens re-emitted without white space, object keys
%   sorted, strings escaped to ASCII, floats in Python's shortest round-trip repr.
  tok = regexp(txt, '"(?:[^"\\]|\\.)*"|-?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?|true|false|null|[{}\[\]:,]', 'match');
  first = cellfun(@(t) t(1), tok);  % the first character of every token
  nested = find(first == '[' | first == '{' | first == ']');
  tok = scalars(tok, first);        % every scalar token in its canonical form, at once
  [out, i] = value(tok, first, nested, 1, true);
  if i <= numel(tok)
    error('gpff:export', 'the export file holds text after its JSON document; export the model again');
  end
end

function [s, i] = value(tok, first, nested, i, top)
  switch first(i)
    case '{'
      keys = {}; vals = {}; i = i + 1;
      while first(i) ~= '}'
        k = tok{i};
        [v, i] = value(tok, first, nested, i + 2, false);  % skip the ':'
        if ~(top && strcmp(k, '"content_sha256"'))
          keys{end + 1} = k; vals{end + 1} = v; %#ok<AGROW>
        end
        if first(i) == ',', i = i + 1; end
      end
      [keys, order] = sort(keys);  % code-point order, as Python's sort_keys (for ASCII keys)
      s = ['{' strjoin(strcat(keys, ':', vals(order)), ',') '}'];
      i = i + 1;
    case '['
      j = nested(find(nested > i, 1));
      if first(j) == ']'  % a flat array (numbers, strings, literals): joined at once
        s = ['[' strjoin(tok(i + 1:2:j - 1), ',') ']'];
        i = j + 1;
        return;
      end
      parts = {}; i = i + 1;
      while first(i) ~= ']'
        [parts{end + 1}, i] = value(tok, first, nested, i, false); %#ok<AGROW>
        if first(i) == ',', i = i + 1; end
      end
      s = ['[' strjoin(parts, ',') ']'];
      i = i + 1;
    otherwise
      s = tok{i}; i = i + 1;
  end
end

function c = scalars(c, first)
%SCALARS  Canonical forms of scalar tokens: strings re-escaped, floats as Python's repr, the rest as written.
  for k = find(first == '"'), c{k} = json_string(c{k}); end
  num = first == '-' | (first >= '0' & first <= '9');
  isfloat = num;
  isfloat(num) = cellfun(@(t) any(t == '.' | t == 'e' | t == 'E'), c(num));
  if any(isfloat)
    c(isfloat) = py_floats(str2double(c(isfloat)));
  end
end

function s = json_string(t)
%JSON_STRING  A string token re-escaped as Python's ensure_ascii does (UTF-16 units above 0x7e as \uXXXX).
  if all(t >= 32 & t <= 126) && ~any(t(2:end-1) == '\')
    s = t; return;  % plain ASCII: unchanged
  end
  u = utf16_units(double(t(2:end-1)));
  s = '"';
  for c = u
    switch c
      case 34, s = [s '\"']; %#ok<AGROW>
      case 92, s = [s '\\']; %#ok<AGROW>
      case 10, s = [s '\n']; %#ok<AGROW>
      case 13, s = [s '\r']; %#ok<AGROW>
      case 9,  s = [s '\t']; %#ok<AGROW>
      case 8,  s = [s '\b']; %#ok<AGROW>
      case 12, s = [s '\f']; %#ok<AGROW>
      otherwise
        if c < 32 || c > 126, s = [s sprintf('\\u%04x', c)]; else, s = [s char(c)]; end %#ok<AGROW>
    end
  end
  s = [s '"'];
end

function u = utf16_units(b)
%UTF16_UNITS  UTF-16 code units of JSON string content given as UTF-8 bytes, JSON escapes decoded.
  u = []; k = 1;
  esc = struct('b', 8, 'f', 12, 'n', 10, 'r', 13, 't', 9);
  while k <= numel(b)
    c = b(k);
    if c == 92  % backslash escape
      e = char(b(k + 1));
      if e == 'u', u(end + 1) = hex2dec(char(b(k + 2:k + 5))); k = k + 6; %#ok<AGROW>
      elseif isfield(esc, e), u(end + 1) = esc.(e); k = k + 2; %#ok<AGROW>
      else, u(end + 1) = double(e); k = k + 2; end %#ok<AGROW>
      continue;
    end
    if c < 128, n = 0; cp = c;
    elseif c >= 240, n = 3; cp = c - 240;
    elseif c >= 224, n = 2; cp = c - 224;
    else, n = 1; cp = c - 192; end
    for j = 1:n, cp = cp * 64 + (b(k + j) - 128); end
    k = k + n + 1;
    if cp >= 65536  % surrogate pair, as Python escapes it
      cp = cp - 65536; u = [u, 55296 + floor(cp / 1024), 56320 + mod(cp, 1024)]; %#ok<AGROW>
    else
      u(end + 1) = cp; %#ok<AGROW>
    end
  end
end

function s = py_floats(x)
%PY_FLOATS  Python's repr of floats x (a vector), as a cell row: the fewest %g digits that round-trip
%   (found by bisection: round-tripping is monotone in the number of digits), fixed notation for
%   decimal exponents -4..15 with at least one digit after the point, else d.ddde+XX.
  x = x(:)'; n = numel(x);
  lo = ones(1, n); hi = 17 * ones(1, n);
  while any(lo < hi)
    p = floor((lo + hi) / 2);
    ok = sscanf(sprintf('%.*g ', [p; x]), '%f')' == x;
    hi(ok) = p(ok); lo(~ok) = p(~ok) + 1;
  end
  s = strsplit(sprintf('%.*g\n', [lo; x]), sprintf('\n'));
  s = s(1:n);
  sci = cellfun(@(t) any(t == 'e'), s);
  for k = find(sci)  % %g is scientific from exponent p on, Python from 16
    ex = sscanf(s{k}(find(s{k} == 'e', 1) + 1:end), '%d');
    if ex >= -4 && ex < 16, s{k} = sprintf('%.0f', x(k)); end
  end
  plain = ~cellfun(@(t) any(t == '.' | t == 'e'), s);
  s(plain) = strcat(s(plain), '.0');  % 100 -> 100.0, -0 -> -0.0
end

function h = sha256_hex(s)
%SHA256_HEX  SHA-256 of an ASCII string as 64 lowercase hex digits (Octave: hash; MATLAB: Java).
  if exist('OCTAVE_VERSION', 'builtin')
    h = hash('sha256', s);
  else
    md = java.security.MessageDigest.getInstance('SHA-256');
    d = typecast(md.digest(uint8(s)), 'uint8');
    h = lower(reshape(dec2hex(d, 2)', 1, []));
  end
end
