import pytest

from albo.output_format import OutputFormatError, check_output, describe_formats

FORMATS = {".npz": "NumPy archive", ".csv": "text table"}


def test_the_extension_picks_the_format(tmp_path):
    assert check_output(tmp_path / "d.NPZ", FORMATS, what="output") == ".npz"
    assert check_output(tmp_path / "d.csv", FORMATS, what="output") == ".csv"


@pytest.mark.parametrize("name", ["s.txt", "s", "s.npz.bak"])
def test_other_extensions_are_refused_with_the_choices(tmp_path, name):
    with pytest.raises(OutputFormatError) as caught:
        check_output(tmp_path / name, FORMATS, what="albo descriptors output")
    message = str(caught.value)
    assert name in message and ".npz (NumPy archive) or .csv (text table)" in message


def test_missing_folder_and_folder_targets_are_refused(tmp_path):
    with pytest.raises(OutputFormatError, match="does not exist; create it first"):
        check_output(tmp_path / "no" / "d.npz", FORMATS, what="output")
    (tmp_path / "d.npz").mkdir()
    with pytest.raises(OutputFormatError, match="is a folder"):
        check_output(tmp_path / "d.npz", FORMATS, what="output")


def test_describe_one_format():
    assert describe_formats({".ply": "mesh"}) == ".ply (mesh)"
