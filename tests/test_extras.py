"""Optional dependencies fail with a message that names the extra to install."""

import pytest

from flutter_ros.extras import EXTRAS, require


def test_a_missing_optional_module_names_its_extra() -> None:
    with pytest.raises(ModuleNotFoundError, match=r"pip install 'flutter_ros\[plot\]'") as caught:
        require("flutter_ros_no_such_module", extra="plot", purpose="plotting")
    assert caught.value.name == "flutter_ros_no_such_module"


def test_installed_modules_pass() -> None:
    require("numpy", extra="plot", purpose="nothing")
    assert set(EXTRAS) == {"plot", "sweep"}
