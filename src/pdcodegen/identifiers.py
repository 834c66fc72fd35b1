"""The identifiers a spec's names may not become: C and Python rules, and the generated code's own.

A spec's names become identifiers of the generated code: the robot's name is the prefix of every
C symbol and the name of the files (`<name>.h`, `<name>.c`, `<name>.py`, imported as a module);
a run-time parameter's name is a field of the C struct `<name>_params` (read only as `p->name`,
so it never meets a C local) and a keyword-only argument of the Python functions. What those
positions can collide with is listed here, once, each entry with what it is, and
`runtime_clash` / `robot_clash` say whether a name is refused and why. The emit stage checks that
every argument name it generates is in `GENERATED_ARGUMENTS` (an internal error otherwise), so
this table cannot fall behind the generated code.

These are the output languages' rules, yet the spec stage applies them: a name that would break
the generated code is bad input, refused while the spec is read (exit 2, naming the file and the
field, before any stage runs or anything is written), by `load_spec` whoever calls it. So this
module sits below the stages, beside `safe_text` (the same idea for free text): the spec stage
imports no later stage, and emit would be one. It imports nothing of the package.

The tables are fixed text, not read from the running interpreter or compiler, so whether a spec
is accepted is the same on every machine (`tests/test_names.py` checks they cover the running
Python's keywords, built-ins and standard modules).
"""

from __future__ import annotations

import re

# Every argument name of a generated function (C and Python), and the C locals of the public
# functions: a run-time parameter is a keyword argument beside them (Python refuses a
# duplicate argument).
GENERATED_ARGUMENTS = frozenset(
    {
        "q", "dq", "tau", "q_d", "dq_d", "ddq_d", "kp", "kv", "alpha", "beta", "t",
        "p", "p_values", "M", "C", "G", "F", "b", "ff", "ddq", "Y", "theta", "dq_r", "ddq_r",
        "theta_hat", "lam", "kd", "gamma", "dtheta_hat", "T", "J",
    }
)  # fmt: skip
# the generated bodies' own variables: w0 (intermediates), t0 (batch temporaries), p0 ...
GENERATED_PATTERN = re.compile(r"[wtp]\d+")

# C keywords: C89/C99, C11 spelled as C23 keywords, C23, GNU extensions, and C++'s (the header
# is included from C++: `extern "C"`), with the <iso646.h> operator names C++ reserves.
C_KEYWORDS = frozenset(
    {
        # C89 / C99
        "auto", "break", "case", "char", "const", "continue", "default", "do", "double",
        "else", "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long",
        "register", "restrict", "return", "short", "signed", "sizeof", "static", "struct",
        "switch", "typedef", "union", "unsigned", "void", "volatile", "while",
        # C23 (and the C11 macros of <stdalign.h>, <stdbool.h>, <assert.h>, <threads.h>)
        "alignas", "alignof", "bool", "constexpr", "false", "nullptr", "static_assert",
        "thread_local", "true", "typeof", "typeof_unqual",
        # GNU C
        "asm", "main",
        # C++
        "catch", "class", "const_cast", "consteval", "constinit", "co_await", "co_return",
        "co_yield", "concept", "decltype", "delete", "dynamic_cast", "explicit", "export",
        "friend", "mutable", "namespace", "new", "noexcept", "operator", "private",
        "protected", "public", "reinterpret_cast", "requires", "static_cast", "template",
        "this", "throw", "try", "typeid", "typename", "using", "virtual", "wchar_t",
        "char8_t", "char16_t", "char32_t",
        "and", "and_eq", "bitand", "bitor", "compl", "not", "not_eq", "or", "or_eq", "xor",
        "xor_eq",
    }
)  # fmt: skip

# Macros with lower-case letters of the headers the generated C includes (<math.h>) and the
# ones firmware includes beside it (<stdint.h>, <stddef.h>, <stdbool.h>, <errno.h>,
# <complex.h>, <stdnoreturn.h>, <assert.h>): a struct field named like an object-like one is
# replaced by the preprocessor. The function-like ones (isnan, offsetof, ...) only expand before
# "(", but a C library may define them object-like too, so they are refused as well. Names
# without a lower-case letter (NAN, EDOM, INT8_MAX) and the POSIX/GNU <math.h> constants
# (M_PI, and M_PIl, M_PIf128, ... of _GNU_SOURCE) are added below.
C_MACROS = frozenset(
    {
        "math_errhandling", "errno", "complex", "imaginary", "noreturn", "assert",
        "offsetof", "unreachable", "signgam", "isnan", "isinf", "isfinite", "isnormal",
        "signbit", "fpclassify", "isgreater", "isgreaterequal", "isless", "islessequal",
        "islessgreater", "isunordered", "iseqsig", "issignaling", "issubnormal", "iszero",
        "iscanonical",
        *(
            f"M_{base}{suffix}"
            for base in ("E", "LOG2E", "LOG10E", "LN2", "LN10", "PI", "PI_2", "PI_4", "1_PI",
                         "2_PI", "2_SQRTPI", "SQRT2", "SQRT1_2")
            for suffix in ("l", "f", "f16", "f32", "f64", "f128", "f32x", "f64x", "f128x")
        ),
    }
)  # fmt: skip
_C_MACRO_RULE = re.compile(r"[^a-z]*")  # no lower-case letter: macro territory (NAN, EDOM, ...)

# Python's keywords and soft keywords (3.11 to 3.14).
PYTHON_KEYWORDS = frozenset(
    {
        "False", "None", "True", "and", "as", "assert", "async", "await", "break", "class",
        "continue", "def", "del", "elif", "else", "except", "finally", "for", "from", "global",
        "if", "import", "in", "is", "lambda", "nonlocal", "not", "or", "pass", "raise",
        "return", "try", "while", "with", "yield", "match", "case", "_", "type",
    }
)  # fmt: skip

# Python's built-in names (3.11 to 3.14): a keyword argument of such a name would shadow the
# built-in the function body calls (abs, max, float, type, TypeError, ...).
PYTHON_BUILTINS = frozenset(
    {
        "ArithmeticError", "AssertionError", "AttributeError", "BaseException",
        "BaseExceptionGroup", "BlockingIOError", "BrokenPipeError", "BufferError",
        "BytesWarning", "ChildProcessError", "ConnectionAbortedError", "ConnectionError",
        "ConnectionRefusedError", "ConnectionResetError", "DeprecationWarning", "EOFError",
        "Ellipsis", "EncodingWarning", "EnvironmentError", "Exception", "ExceptionGroup",
        "False", "FileExistsError", "FileNotFoundError", "FloatingPointError", "FutureWarning",
        "GeneratorExit", "IOError", "ImportError", "ImportWarning", "IndentationError",
        "IndexError", "InterruptedError", "IsADirectoryError", "KeyError", "KeyboardInterrupt",
        "LookupError", "MemoryError", "ModuleNotFoundError", "NameError", "None",
        "NotADirectoryError", "NotImplemented", "NotImplementedError", "OSError",
        "OverflowError", "PendingDeprecationWarning", "PermissionError", "ProcessLookupError",
        "PythonFinalizationError", "RecursionError", "ReferenceError", "ResourceWarning",
        "RuntimeError", "RuntimeWarning", "StopAsyncIteration", "StopIteration", "SyntaxError",
        "SyntaxWarning", "SystemError", "SystemExit", "TabError", "TimeoutError", "True",
        "TypeError", "UnboundLocalError", "UnicodeDecodeError", "UnicodeEncodeError",
        "UnicodeError", "UnicodeTranslateError", "UnicodeWarning", "UserWarning", "ValueError",
        "Warning", "ZeroDivisionError", "abs", "aiter", "all", "anext", "any", "ascii", "bin",
        "bool", "breakpoint", "bytearray", "bytes", "callable", "chr", "classmethod", "compile",
        "complex", "copyright", "credits", "delattr", "dict", "dir", "divmod", "enumerate",
        "eval", "exec", "exit", "filter", "float", "format", "frozenset", "getattr", "globals",
        "hasattr", "hash", "help", "hex", "id", "input", "int", "isinstance", "issubclass",
        "iter", "len", "license", "list", "locals", "map", "max", "memoryview", "min", "next",
        "object", "oct", "open", "ord", "pow", "print", "property", "quit", "range", "repr",
        "reversed", "round", "set", "setattr", "slice", "sorted", "staticmethod", "str", "sum",
        "super", "tuple", "type", "vars", "zip",
    }
)  # fmt: skip

# Headers of the C standard library (C89 to C23) and the common POSIX/glibc ones: a robot of
# such a name writes `<name>.h`, which `#include <name.h>` then finds with `-I` on the output.
C_HEADERS = frozenset(
    {
        "assert", "complex", "ctype", "errno", "fenv", "float", "inttypes", "iso646", "limits",
        "locale", "math", "setjmp", "signal", "stdalign", "stdarg", "stdatomic", "stdbit",
        "stdbool", "stdckdint", "stddef", "stdint", "stdio", "stdlib", "stdnoreturn", "string",
        "tgmath", "threads", "time", "uchar", "wchar", "wctype",
        "aio", "cpio", "dirent", "dlfcn", "fcntl", "fmtmsg", "fnmatch", "ftw", "glob", "grp",
        "iconv", "langinfo", "libgen", "monetary", "mqueue", "ndbm", "netdb", "nl_types",
        "poll", "pthread", "pwd", "regex", "sched", "search", "semaphore", "spawn", "strings",
        "stropts", "syslog", "tar", "termios", "trace", "ulimit", "unistd", "utime", "utmp",
        "utmpx", "wordexp", "alloca", "malloc", "memory", "endian", "features", "byteswap",
        "err", "error", "getopt", "libintl", "values", "elf", "link", "paths", "sysexits",
    }
)  # fmt: skip

# Python's standard modules (3.11 to 3.14, the names a robot's lower-case name can take), and
# what the generated module imports or is used with.
PYTHON_MODULES = frozenset(
    {
        "abc", "aifc", "annotationlib", "antigravity", "argparse", "array", "ast", "asynchat",
        "asyncio", "asyncore", "atexit", "audioop", "base64", "bdb", "binascii", "bisect",
        "builtins", "bz2", "calendar", "cgi", "cgitb", "chunk", "cmath", "cmd", "code",
        "codecs", "codeop", "collections", "colorsys", "compileall", "compression",
        "concurrent", "configparser", "contextlib", "contextvars", "copy", "copyreg", "crypt",
        "csv", "ctypes", "curses", "dataclasses", "datetime", "dbm", "decimal", "difflib",
        "dis", "distutils", "doctest", "email", "encodings", "ensurepip", "enum", "errno",
        "faulthandler", "fcntl", "filecmp", "fileinput", "fnmatch", "fractions", "ftplib",
        "functools", "gc", "genericpath", "getopt", "getpass", "gettext", "glob", "graphlib",
        "grp", "gzip", "hashlib", "heapq", "hmac", "html", "http", "idlelib", "imaplib",
        "imghdr", "imp", "importlib", "inspect", "io", "ipaddress", "itertools", "json",
        "keyword", "lib2to3", "linecache", "locale", "logging", "lzma", "mailbox", "mailcap",
        "marshal", "math", "mimetypes", "mmap", "modulefinder", "msilib", "msvcrt",
        "multiprocessing", "netrc", "nis", "nntplib", "nt", "ntpath", "nturl2path", "numbers",
        "opcode", "operator", "optparse", "os", "ossaudiodev", "pathlib", "pdb", "pickle",
        "pickletools", "pipes", "pkgutil", "platform", "plistlib", "poplib", "posix",
        "posixpath", "pprint", "profile", "pstats", "pty", "pwd", "py_compile", "pyclbr",
        "pydoc", "pydoc_data", "pyexpat", "queue", "quopri", "random", "re", "readline",
        "reprlib", "resource", "rlcompleter", "runpy", "sched", "secrets", "select",
        "selectors", "shelve", "shlex", "shutil", "signal", "site", "smtpd", "smtplib",
        "sndhdr", "socket", "socketserver", "spwd", "sqlite3", "sre_compile", "sre_constants",
        "sre_parse", "ssl", "stat", "statistics", "string", "stringprep", "struct",
        "subprocess", "sunau", "symtable", "sys", "sysconfig", "syslog", "tabnanny", "tarfile",
        "telnetlib", "tempfile", "termios", "textwrap", "this", "threading", "time", "timeit",
        "tkinter", "token", "tokenize", "tomllib", "trace", "traceback", "tracemalloc", "tty",
        "turtle", "turtledemo", "types", "typing", "unicodedata", "unittest", "urllib", "uu",
        "uuid", "venv", "warnings", "wave", "weakref", "webbrowser", "winreg", "winsound",
        "wsgiref", "xdrlib", "xml", "xmlrpc", "zipapp", "zipfile", "zipimport", "zlib",
        "zoneinfo",
        # the test package (not in sys.stdlib_module_names), the modules `site` imports at
        # start-up, what the generated module imports or its docs name, and the tool itself
        "test", "sitecustomize", "usercustomize", "numpy", "scipy", "pdcodegen",
    }
)  # fmt: skip
# names Windows refuses as file names, whatever the extension
WINDOWS_DEVICES = frozenset(
    {"con", "prn", "aux", "nul", *(f"com{i}" for i in range(10)), *(f"lpt{i}" for i in range(10))}
)


def c_identifier_clash(name: str) -> str | None:
    """What `name` is in C, where an identifier of that name breaks: None if nothing."""
    if name in C_KEYWORDS:
        return "a C or C++ keyword"
    if name in C_MACROS or _C_MACRO_RULE.fullmatch(name):
        return "a C library macro (or a name without lower-case letters, which macros use)"
    return None


def python_identifier_clash(name: str) -> str | None:
    """What `name` is in Python, where a keyword argument of that name breaks: None if
    nothing."""
    if name in PYTHON_KEYWORDS:
        return "a Python keyword"
    if name in PYTHON_BUILTINS:
        return "a Python built-in the generated functions could shadow"
    return None


def runtime_clash(name: str) -> str | None:
    """Why a run-time parameter may not be called `name` (a C struct field and a Python
    keyword argument of every generated function), or None."""
    if name in GENERATED_ARGUMENTS or GENERATED_PATTERN.fullmatch(name):
        return "an argument or variable of the generated functions"
    return c_identifier_clash(name) or python_identifier_clash(name)


def robot_clash(name: str) -> str | None:
    """Why a robot may not be called `name` (its files `<name>.h`, `<name>.c`, `<name>.py` and
    the module `<name>`), or None."""
    if name in C_HEADERS:
        return f"a C library header (<{name}.h>), which the generated {name}.h would shadow"
    if name in PYTHON_MODULES:
        return f"a Python module the generated {name}.py would shadow (import {name})"
    if name in PYTHON_KEYWORDS:
        return "a Python keyword, so the generated module could not be imported"
    if name in WINDOWS_DEVICES:
        return "a device name Windows refuses as a file name"
    return None
