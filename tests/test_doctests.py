"""The examples in the docstrings run and print what they say."""

import doctest

import pytest

import labgyro.ring


@pytest.mark.parametrize("module", [labgyro.ring], ids=lambda module: module.__name__)
def test_docstring_examples(module):
    result = doctest.testmod(module)
    assert result.attempted > 0
    assert result.failed == 0
