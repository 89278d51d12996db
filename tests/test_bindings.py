"""The bindings are generated from the firmware's headers: nothing can drift."""
import pathlib
import re

from pyfc._core import ffi, lib
from pyfc._status import message, name

HEADERS = pathlib.Path(__file__).resolve().parents[1] / "c_core" / "include" / "pyfc"


def public_functions():
    text = "\n".join(p.read_text() for p in HEADERS.glob("*.h"))
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    # not a function-pointer typedef (typedef fc_status (*fc_secoc_mac_fn)(...))
    return sorted(set(re.findall(r"^\s*(?!typedef\b)(?:const\s+)?\w+\s*\*?\s*(fc_\w+)\s*\(", text, re.M)))


def test_every_public_function_is_bound():
    names = public_functions()
    assert "fc_quantizer_step" in names and "fc_fuzzy_eval" in names
    missing = [n for n in names if not hasattr(lib, n)]
    assert missing == []


def test_capacities_come_from_the_header():
    text = (HEADERS / "fc_config.h").read_text()
    for macro in ("FC_MAX_ORDER", "FC_MAX_NEIGHBOURS", "FC_MAX_RULES", "FC_QUANT_MAX_LEVELS"):
        default = int(re.search(rf"#define {macro} (\d+)", text).group(1))
        assert getattr(lib, macro) == default


def test_python_is_built_in_double():
    assert ffi.sizeof("fc_real") == 8


def test_every_status_has_a_message_and_a_name():
    assert lib.FC_OK == 0 and message(0) == "ok"
    for code in range(1, lib.FC_STATUS_COUNT):
        assert message(code) not in ("", "ok", "unknown status code")
        assert name(code).startswith("FC_E_")
    assert message(lib.FC_STATUS_COUNT) == "unknown status code"
    assert message(-1) == "unknown status code"
    assert "1..16" in message(lib.FC_E_FUZZY_RULES)  # the capacity is in the text
