"""What the errors tests of the tiers share (tests/unit, tests/integration, tests/validation)."""



def assert_one_line(rc, out, err, must_name):
    assert rc == 2, err
    assert "Traceback" not in out + err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("taichi-chaff: error: "), err
    assert must_name in lines[0]
