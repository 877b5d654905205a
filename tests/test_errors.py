"""Errors survive pickling (the process backend of ``ltlcert reproduce`` sends them back)."""

import pickle

import pytest

from ltlcert import errors


@pytest.mark.parametrize("err", [
    errors.LTLSyntaxError("expected a formula", "F(a & ", 6),
    errors.HOAError("unexpected token", 3, "a.hoa"),
    errors.DRNError("bad row", None, None),
    errors.ConfigError("unknown key 'x'"),
    errors.TrainingError("diverged"),
])
def test_errors_pickle_with_their_fields(err):
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is type(err) and str(back) == str(err)
    for field in ("text", "position", "line", "source", "reason"):
        assert getattr(back, field, None) == getattr(err, field, None)
    assert isinstance(back, errors.LtlcertError)
