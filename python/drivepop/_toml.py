"""The given keys of a study as a nested dict, and that dict as TOML text (internal).

A study's keys are ``section.key`` (``seed`` alone at the top) plus the arrays of tables
``[[sweep.axis]]`` and ``[[sensitivity.input]]``. ``dump`` writes one key a line and returns,
for every line, the dotted key it sets, so that a message naming a line of the generated text
can name where the key came from instead.
"""
import math
import numbers
from collections.abc import Mapping

TABLE_ARRAYS = ("sweep.axis", "sensitivity.input")


def nest(config):
    """A mapping of dotted or nested keys as the nested dict of TOML's structure (copied)."""
    if not isinstance(config, Mapping):
        raise TypeError(f"a study's configuration is a mapping of keys, not {type(config).__name__}")
    out = {}
    for key, value in config.items():
        if not isinstance(key, str):
            raise TypeError(f"configuration keys are str, not {type(key).__name__} ({key!r})")
        if isinstance(value, Mapping):
            for sub, v in nest(value).items():
                _put(out, f"{key}.{sub}", v)
        else:
            _put(out, key, value)
    return out


def _put(out, dotted, value):
    head, _, tail = dotted.partition(".")
    if not tail:
        out[head] = _plain(value, dotted)
        return
    section = out.setdefault(head, {})
    if not isinstance(section, dict):
        raise TypeError(f"'{head}' is a section of keys, not a value ({head} = {section!r})")
    if dotted in TABLE_ARRAYS:
        section[tail] = [nest(t) for t in value]
    else:
        _put(section, tail, value)


def _plain(value, key):
    """numpy scalars and arrays as Python numbers and lists."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(value, list):
        return [_plain(v, key) for v in value]
    return value


def flatten(given):
    """The nested dict as {dotted key: value}, the arrays of tables kept as lists."""
    out = {}
    for key, value in given.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                dotted = f"{key}.{sub}"
                if isinstance(v, dict):
                    for k2, v2 in flatten(v).items():
                        out[f"{dotted}.{k2}"] = v2
                else:
                    out[dotted] = v
        else:
            out[key] = value
    return out


def value_text(v, key=""):
    """A value as TOML."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        x = float(v)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(v, str):
        out = ['"']
        for ch in v:
            if ch in '"\\':
                out.append("\\" + ch)
            elif ord(ch) < 0x20 or ord(ch) == 0x7F:
                out.append(f"\\u{ord(ch):04X}")
            else:
                out.append(ch)
        return "".join(out) + '"'
    if isinstance(v, list):
        return "[" + ", ".join(value_text(x, key) for x in v) + "]"
    raise TypeError(f"{key} = {v!r}: a configuration value is a number, a string, a bool "
                    f"or a list of them, not {type(v).__name__}")


def dump(given):
    """(text, {line number: dotted key}) of the nested dict."""
    lines, keys = [], {}

    def emit(line, key=None):
        lines.append(line)
        if key is not None:
            keys[len(lines)] = key

    for key, value in given.items():
        if not isinstance(value, dict):
            emit(f"{key} = {value_text(value, key)}", key)
    for section, body in given.items():
        if not isinstance(body, dict):
            continue
        plain = [(k, v) for k, v in body.items() if f"{section}.{k}" not in TABLE_ARRAYS]
        if plain:
            emit("")
            emit(f"[{section}]")
            for k, v in plain:
                emit(f"{k} = {value_text(v, f'{section}.{k}')}", f"{section}.{k}")
    for name in TABLE_ARRAYS:
        section, _, sub = name.partition(".")
        for table in given.get(section, {}).get(sub, []) if isinstance(given.get(section), dict) else []:
            owner = table.get("parameter", name)
            emit("")
            emit(f"[[{name}]]", owner)
            for k, v in table.items():
                emit(f"{k} = {value_text(v, f'{name}.{k}')}", owner)
    return "\n".join(lines) + "\n", keys
