"""Fault injection for tests/test_write_faults.py: on PYTHONPATH, Python imports this in
every process it starts (a run, a sweep's pool workers). When TIDEM_KILL_AT holds a JSON
{"name": GLOB, "nth": N, "beside": NAME, "not_beside": NAME, "marker": PATH} ("beside" and
"not_beside" optional), the process kills itself with SIGKILL at its N-th atomic write
(tidem/io/atomic.py's os.replace) of a file whose name matches GLOB, counting only writes
made while a file "beside" lies in the same folder and "not_beside" does not, after the
temporary is written and before it replaces the file. The marker file makes it fire once
across all processes."""
import fnmatch
import json
import os
import signal

_spec = json.loads(os.environ.get("TIDEM_KILL_AT") or "null")
if _spec:
    _replace, _seen = os.replace, [0]

    def _replace_or_die(src, dst, *args, **kwargs):
        folder, name = os.path.split(os.fspath(dst))
        if (fnmatch.fnmatch(name, _spec["name"]) and not os.path.exists(_spec["marker"])
                and (not _spec.get("beside") or os.path.exists(os.path.join(folder, _spec["beside"])))
                and not (_spec.get("not_beside") and os.path.exists(os.path.join(folder, _spec["not_beside"])))):
            _seen[0] += 1
            if _seen[0] == _spec["nth"]:
                open(_spec["marker"], "w").close()
                os.kill(os.getpid(), signal.SIGKILL)
        return _replace(src, dst, *args, **kwargs)

    os.replace = _replace_or_die
