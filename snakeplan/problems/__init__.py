"""Named planning problems: strict loading of ``snakeplan.problem/1`` TOML files.

The named problems live in the top-level ``problems/`` folder, installed with the package as
``snakeplan._problems``, so they load after ``pip install`` from any working directory. Any
other path to a TOML file loads too. Loading is strict: an unknown key lists the valid keys;
a wrong type or an out-of-range value names the file, the key and the reason.

A problem file is untrusted input: reading it runs no code and writes nothing. Only a
regular file is opened (a directory, FIFO or device is refused from its ``stat``), at most
:data:`~snakeplan.bounds.MAX_PROBLEM_BYTES` (1 MiB) of it, as UTF-8 text; every value is
checked by its key (:mod:`snakeplan.schema`: the length of every list, the type, every number
finite and in range) and every size against :mod:`snakeplan.bounds` before anything is built,
and the ``[solver] ipopt`` table against the allowlist of :mod:`snakeplan.schema.ipopt`
(no option may name a file or a library). A message shows a value cut to one short line.

The package, one concept per module (each imports only those listed above it):

- :mod:`~snakeplan.problems.reader`: finding and reading a problem file: the shipped names
  (:func:`names`), the file a name or path reads (:func:`problem_path`), its text read as
  untrusted input within the bounds (:func:`read_problem_text`) and its TOML
  (:func:`parse_toml`);
- :mod:`~snakeplan.problems.overrides`: ``--set`` and overrides: one dotted key set in the
  data (:func:`set_key`), a command-line value read as TOML (:func:`parse_value`);
- :mod:`~snakeplan.problems.conversion`: the strict conversion of file data into a
  :class:`~snakeplan.schema.problem.Problem` (:func:`problem_from_dict`: every key and
  value, the sizes, the IPOPT options, the named system or the robot table);
- :mod:`~snakeplan.problems.writer`: the TOML writer (:func:`problem_to_toml`);
- :mod:`~snakeplan.problems.loader`: loading a named problem or a problem file
  (:func:`load_problem_data`, :func:`load_problem`), :func:`describe` and :func:`is_plan`.

The tables and keys of the file (``KEYS``, ``TYPES``, ``SCHEMA``, :func:`check_value`,
:func:`check_choice`) are :mod:`snakeplan.schema.keys`'s, re-exported here.
"""

from ..schema.keys import KEYS, SCHEMA, TYPES, check_choice, check_value
from .conversion import problem_from_dict
from .loader import describe, is_plan, load_problem, load_problem_data
from .overrides import parse_value, set_key
from .reader import names, parse_toml, problem_path, read_problem_text
from .writer import problem_to_toml

__all__ = ["KEYS", "SCHEMA", "TYPES", "check_choice", "check_value", "describe", "is_plan", "load_problem",
           "load_problem_data", "names", "parse_toml", "parse_value", "problem_from_dict", "problem_path",
           "problem_to_toml", "read_problem_text", "set_key"]
