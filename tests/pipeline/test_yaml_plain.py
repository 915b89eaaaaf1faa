"""Plain-data YAML: bounded work for any input, one configuration error for anything else."""

import resource
import time

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sedflow.pipeline.config import ConfigError, load_config, parse_config
from sedflow.pipeline.yaml_plain import PlainYAMLError, load_plain

QUICK = "configs/quick.yaml"


def _bomb(levels: int) -> str:
    """The 'billion laughs' document: 9**levels strings from a few hundred bytes."""
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for k in range(1, levels):
        refs = ",".join([f"*a{k - 1}"] * 9)
        lines.append(f"a{k}: &a{k} [{refs}]")
    return "\n".join(lines) + "\n"


def test_alias_bomb_is_refused_before_expansion(tmp_path):
    text = _bomb(9)  # 9**9 = 387 M strings once expanded; PyYAML + a JSON copy took 49 s, 4.6 GB
    assert len(text) < 1000
    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    t = time.perf_counter()
    with pytest.raises(ConfigError, match="anchor '&a0' is not accepted"):
        load_config(path)
    assert time.perf_counter() - t < 1.0


def test_aliases_anchors_tags_duplicates_are_named_with_their_line():
    with pytest.raises(PlainYAMLError, match=r"line 2, column 4: alias '\*x'"):
        load_plain("a: 1\nb: *x\n")
    with pytest.raises(PlainYAMLError, match="tag 'tag:yaml.org,2002:binary'"):
        load_plain("name: !!binary aGVsbG8=\n")
    with pytest.raises(PlainYAMLError, match="tag 'tag:yaml.org,2002:set'"):
        load_plain("s: !!set {a, b}\n")
    with pytest.raises(PlainYAMLError, match="tag '!python/object"):
        load_plain("x: !python/object:os.system ls\n")
    with pytest.raises(PlainYAMLError, match=r"line 3, column 3: duplicate key 'tol' \(first at "
                                             r"line 2, column 3\)"):
        load_plain("flow:\n  tol: 1\n  tol: 2\n")
    with pytest.raises(PlainYAMLError, match="key '1' is not a string"):
        load_plain("1: a\n")


def test_plain_scalars_dates_stay_strings_and_1e_floats_are_floats():
    d = load_plain("name: 2020-01-01\ntol: 1e-6\nn: 1e5\nw: 50\nq: 'x'\nb: true\nz: null\n")
    assert d == {"name": "2020-01-01", "tol": 1e-6, "n": 1e5, "w": 50, "q": "x", "b": True,
                 "z": None}
    assert yaml.safe_load("tol: 1e-6")["tol"] == "1e-6"  # why: PyYAML reads YAML 1.1


def _base():
    return load_plain(open(QUICK).read())


@pytest.mark.parametrize("key, value, message", [
    ("flow.tau", ".inf", "flow.tau: inf: Input should be a finite number"),
    ("flow.tol", ".nan", "flow.tol: nan: Input should be a finite number"),
    ("flow.window", "51", "flow.window: 51: Input should be a multiple of 2"),
    ("flow.max_steps", "40", "max_steps: 40 must be >= window"),
    ("deposition.fill_height", ".inf", "deposition.fill_height: inf"),
    ("seed", "true", "seed: True is a boolean; expected a number"),
    ("deposition.n_grains", "false", "n_grains: False is a boolean"),
    ("seed", "100000000000000000000000", "less than or equal to 9223372036854775807"),
    ("name", "../elsewhere", "must be a plain folder name"),
    ("output.dir", "runs/{nme}", "uses ['nme']; the only placeholder is {name}"),
])
def test_validate_refuses_what_the_run_would_refuse(key, value, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]").replace("{", r"\{")
                       .replace("}", r"\}")):
        parse_config(_base(), QUICK, [f"{key}={value}"])


def test_a_date_is_a_string_name():
    assert parse_config(_base(), QUICK, ["name=2020-01-01"]).name == "2020-01-01"


_scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**70, 2**70),
                     st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
_keys = st.sampled_from(["name", "seed", "grading", "deposition", "voxels", "flow", "output",
                         "kind", "tau", "tol", "window", "box", "lx", "n_grains", "x", "&a",
                         "*a", "!!set", "- "])
_docs = st.recursive(_scalars, lambda ch: st.lists(ch, max_size=4)
                     | st.dictionaries(_keys, ch, max_size=5), max_leaves=25)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=_docs, junk=st.text(max_size=40), sets=st.lists(st.text(max_size=30), max_size=3))
def test_any_document_ends_in_success_or_a_configuration_error(tmp_path_factory, doc, junk,
                                                               sets):
    """Generated YAML (dumped documents, with random text spliced in) and ``--set`` strings:
    validation either succeeds or raises ConfigError, quickly and in bounded memory."""
    path = tmp_path_factory.mktemp("h") / "c.yaml"
    text = yaml.safe_dump(doc) if not isinstance(doc, float) else str(doc)
    path.write_text(text[: len(text) // 2] + junk + text[len(text) // 2:])
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t = time.perf_counter()
    try:
        load_config(path, sets)
    except ConfigError:
        pass
    assert time.perf_counter() - t < 2.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 200_000  # KiB
