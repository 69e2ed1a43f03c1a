"""The parameter table: defaults, YAML loading and every validation rule."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from afvnn_cli.cli.main import cli
from afvnn_cli.errors import ParamError
from afvnn_cli.params import CONFIG_DIR as CONFIGS
from afvnn_cli.params import Params, describe, from_mapping, load_params


def test_table1_yaml_equals_the_defaults():
    assert load_params(CONFIGS / "table1.yaml") == Params()


def test_paper_table_1_values():
    p = Params()
    assert (p.A_l, p.B_l, p.A_P, p.B_P, p.l, p.tau, p.S_p, p.N_p) == (5, 10, 2, 2, 5, 0.25, 8, 5)


def test_literal_yaml_overrides_only_the_readings():
    lit = load_params(CONFIGS / "literal.yaml")
    assert lit.correlator_sign == 1 and lit.lobula_input == "difference"
    assert lit.replace(correlator_sign=-1, lobula_input="level", direction_sign=-1,
                       direction_input="level") == Params()


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"tau": 0.0}, "tau"),
        ({"tau": 0.6}, "tau"),
        ({"lambda": 0.2}, "lambda"),  # 0.2 * 5 = 1
        ({"N_p": 9}, "N_p"),
        ({"A_l": 0}, "A_l"),
        ({"B_l": -1}, "B_l"),
        ({"A_P": -2.0}, "A_P"),
        ({"B_P": 0.0}, "B_P"),
        ({"width": 100}, "width"),
        ({"height": 48}, "height"),
        ({"tau": "big"}, "tau"),
        ({"l": 2.5}, "l"),
        ({"spike_at_zero": 1}, "spike_at_zero"),
        ({"border": "wrap"}, "border"),
        ({"w_uv": [[1, 2], [3, 4]]}, "w_uv"),
        ({"dt": float("nan")}, "dt"),
        ({"gamma": 1}, "gamma"),
    ],
)
def test_bad_values_are_rejected_naming_the_key(data, key):
    with pytest.raises(ParamError, match=f"'{key}'"):
        from_mapping(data)


def test_integral_float_is_accepted_for_an_int():
    assert from_mapping({"l": 4.0}).l == 4


@pytest.mark.parametrize(
    ("text", "needle"),
    [("", "empty"), ("- 1\n- 2\n", "mapping"), ("tau: [\n", "not valid YAML"),
     ("tau: 0.9\n", "'tau'"), ("foo: 1\n", "unknown parameter 'foo'")],
)
def test_bad_files(tmp_path, text, needle):
    f = tmp_path / "p.yaml"
    f.write_text(text)
    with pytest.raises(ParamError, match=needle):
        load_params(f)


def test_every_field_is_described_with_help_and_source():
    rows = describe()
    assert len(rows) == len(Params().to_dict())
    assert all(r[3] in ("paper", "ours") and r[4] for r in rows)


def test_params_cli_show_validate_and_errors(tmp_path):
    runner = CliRunner()
    shown = runner.invoke(cli, ["params", "show", "--yaml", "--set", "tau=0.3"])
    assert shown.exit_code == 0
    assert "tau: 0.3" in shown.output
    saved = tmp_path / "p.yaml"
    saved.write_text(shown.output)
    assert load_params(saved).tau == 0.3
    ok = runner.invoke(cli, ["params", "validate", str(saved)])
    assert ok.exit_code == 0 and "valid" in ok.output
    bad = tmp_path / "bad.yaml"
    bad.write_text("N_p: 20\n")
    res = runner.invoke(cli, ["params", "validate", str(bad)])
    assert res.exit_code == 2
    assert "'N_p'" in res.output and "Traceback" not in res.output
    res = runner.invoke(cli, ["params", "show", "--set", "tau"])
    assert res.exit_code == 2 and "KEY=VALUE" in res.output


def test_params_cli_lgmd_table():
    runner = CliRunner()
    shown = runner.invoke(cli, ["params", "show", "--model", "lgmd", "--yaml", "--set", "W_I=0.5"])
    assert shown.exit_code == 0 and "W_I: 0.5" in shown.output and "tau" not in shown.output
    ok = runner.invoke(cli, ["params", "validate", "--model", "lgmd",
                             str(CONFIGS / "lgmd.yaml")])
    assert ok.exit_code == 0
    # an LGMD file is not an AFVNN table
    bad = runner.invoke(cli, ["params", "validate", str(CONFIGS / "lgmd.yaml")])
    assert bad.exit_code == 2 and "unknown parameter" in bad.output


def test_a_key_given_twice_is_refused_but_a_merge_may_override(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("tau: 0.3\nl: 5\ntau: 0.2\n")
    with pytest.raises(ParamError, match=r"'tau' given twice \(again at line 3\)"):
        load_params(f)
    # YAML's merge key: the keys given beside it override the merged ones, as YAML says.
    f.write_text("<<: {tau: 0.3, l: 4}\ntau: 0.2\n")
    p = load_params(f)
    assert (p.tau, p.l) == (0.2, 4)


@pytest.mark.parametrize(
    ("base", "changes", "refused"),
    [("table1", {"width": 32, "height": 32, "alarm_rule": "time-to-contact"}, "never alarm"),
     ("table1", {"width": 32, "height": 32, "alarm_rule": "direction-or-expansion"},
      "would be 'direction-and-spikes'"),
     ("forward-camera", {"width": 64, "height": 64, "ttc_local_threshold": 0},
      "on video slower than 28 fps 'time-to-contact' could never alarm"),
     # Each neighbour of those three has an index, or does not need one.
     ("table1", {"width": 32, "height": 32}, None),
     ("table1", {"width": 64, "height": 32, "alarm_rule": "time-to-contact"}, None),
     ("table1", {"width": 32, "height": 32, "alarm_rule": "time-to-contact",
                 "ttc_expansion_gate": -1}, None),
     ("table1", {"width": 32, "height": 32, "alarm_rule": "time-to-contact",
                 "ttc_local_threshold": 0.5}, None),
     ("forward-camera", {"width": 64, "height": 64}, None),
     ("forward-camera", {"width": 64, "height": 64, "ttc_local_threshold": 0,
                         "retina_pool_below_fps": 0}, None),
     ("forward-camera", {"width": 128, "height": 64, "ttc_local_threshold": 0}, None)],
)
def test_a_rule_reading_the_expansion_index_needs_two_direction_blocks(
        base: str, changes: dict[str, object], refused: str | None) -> None:
    table = load_params(base)
    if refused is None:
        assert from_mapping(changes, table).width == changes["width"]
        return
    with pytest.raises(ParamError, match="has one direction block") as caught:
        from_mapping(changes, table)
    assert refused in str(caught.value)
