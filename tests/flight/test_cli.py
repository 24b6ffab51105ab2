import json

from uamctl.cli.main import main


def test_fly_config_errors_name_the_key(tmp_path, capsys):
    cfg = tmp_path / "flight.toml"
    cfg.write_text("[control]\nrate_hz = 1000.0\n")
    assert main(["fly", "--mission", "hover", "--config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "control.rate_hz: 1000.0 is above the maximum 500.0 Hz" in err
    cfg.write_text("[safety]\nmax_tilt = 30\n")
    assert main(["fly", "--mission", "hover", "--config", str(cfg)]) == 2
    assert "unknown key safety.max_tilt" in capsys.readouterr().err


def test_fly_rejects_bad_uri_and_mission(capsys):
    assert main(["fly", "--mission", "hover", "--connect", "serial:///dev/ttyAMA0:12345"]) == 2
    assert "baud 12345 is not one PX4 supports" in capsys.readouterr().err
    assert main(["fly", "--mission", "loop-the-loop"]) == 2
    assert "not one of hover, square, spiral, pick-and-place" in capsys.readouterr().err


def test_waypoint_file_errors_give_the_line(tmp_path, capsys):
    wp = tmp_path / "wp.csv"
    wp.write_text("t,x,y,z\n0,0,0,-2\n5,1,0,-2\n4,2,0,-2\n")
    assert main(["fly", "--mission", str(wp)]) == 2
    assert "line 4: time 4.0 does not increase" in capsys.readouterr().err


def test_default_config_round_trips_through_the_schema():
    from uamctl.app_config import FlightConfig, load_flight_config

    cfg = load_flight_config(None)
    assert cfg.control == FlightConfig().control
    assert cfg.link.component_id == 191 and cfg.control.rate_hz == 250.0
    assert json.dumps(cfg.control.position_law) == '"gftsmc"'
