"""The .weights text format: names are quoted, so no object name can inject lines."""
import numpy as np
import pytest

from facekeep.core import weights_file


@pytest.mark.parametrize("name", ["Body", "my head", "Head\nobject Evil 1\n5.0", 'quote " and \\ back',
                                  "tab\tand\rcr", "Kopf-é-頭", "line\u2028sep", "", "object"])
def test_names_round_trip_and_inject_nothing(name):
    text = weights_file.format_weights([(name, [0.0, 0.5]), ("Second", [1.0])], importance=4.0)
    assert text.isascii()
    assert sum(1 for ln in text.splitlines() if ln.startswith("object ")) == 2
    (n1, w1), (n2, w2) = weights_file.parse(text)
    assert (n1, n2) == (name, "Second")
    np.testing.assert_allclose(w1, [1.0, 3.0])
    np.testing.assert_allclose(w2, [5.0])


def test_a_short_file_is_an_error():
    with pytest.raises(ValueError, match="2 values announced"):
        weights_file.parse('object "a" 2\n1.0\n')
