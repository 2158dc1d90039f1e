"""The files engineers exchange (vehicle, bridge, scenario, route, road and parameter files),
read as safely as a CSV: no file runs code, no file hangs or exhausts a run, and every fault
is refused with a message that names the file, the table, the key and what is allowed.

Both stages read user files, so this package sits below them: `derive/` and `runtime/` may
import it, it imports neither.

- `formats.errors`: `InputError`, the one exception for bad input (exit code 2).
- `formats.files`: regular files only, read with a size limit, decoded strictly.
- `formats.expressions`: arithmetic from files without `eval` (a whitelist of syntax).
- `formats.schema`: keys, types, names and duplicates of TOML tables.
"""
