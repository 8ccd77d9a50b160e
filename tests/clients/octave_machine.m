function n = octave_machine(outbox, inbox, echo_dir, timeout)
%OCTAVE_MACHINE  Plays a real-time target for tests/clients/test_matlab_octave.py, in one Octave process.
%   Answers every <id>.request.mat appearing in OUTBOX (in name order) until OUTBOX/STOP exists or
%   TIMEOUT (s) passes: reads it with gpff_read_request, simulates a known static machine, writes
%   <id>.measured.mat into INBOX with gpff_write_measurement, and writes what it read into
%   ECHO_DIR/<id>.echo.mat (for the test to compare with Python's reading of the request).
%   The machine: the force the move needs, m(p) r'' + c r'''' with m(p) = 0.16 + 0.2 p(1)^2 kg and
%   c = 2e-5 kg s^2, against the feedforward applied, through a spring of k = 2e3 N/m:
%       e = (m(p) r'' + c r'''' - f) / k   (m)
  answered = {};
  t0 = tic;
  n = 0;
  while exist(fullfile(outbox, 'STOP'), 'file') ~= 2 && toc(t0) < timeout
    files = dir(fullfile(outbox, '*.request.mat'));
    names = sort({files.name});
    for i = 1:numel(names)
      if any(strcmp(names{i}, answered)), continue; end
      req = gpff_read_request(fullfile(outbox, names{i}));
      D = gpff_derivatives(req.reference, req.ts, 4);
      m = 0.16 + 0.2 * req.position(1) ^ 2;
      e = (m * D(:, :, 3) + 2e-5 * D(:, :, 5) - req.feedforward) / 2e3;
      echo_file = fullfile(echo_dir, [req.request_id '.echo.mat']);
      save(echo_file, '-struct', 'req', '-v7');
      gpff_write_measurement(fullfile(inbox, [req.request_id '.measured.mat']), req, e);
      answered{end + 1} = names{i}; %#ok<AGROW>
      n = n + 1;
    end
    pause(0.01);
  end
  printf('answered %d requests\n', n);
end
