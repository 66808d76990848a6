"""launch/segman_planner.launch.py, for full ROS installs: it parses, starts the right executable
of the right package with config/segman.yaml from the package's share, and setup.py installs it.
(`launch` is not installable here; when it is importable the description is also loaded.)"""
import ast
import importlib.metadata
import importlib.util

import yaml
from conftest import ROOT

LAUNCH = ROOT / "launch" / "segman_planner.launch.py"


def _tree():
    return ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))


def _constants(tree) -> dict:
    out = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            try:
                out[node.targets[0].id] = ast.literal_eval(node.value)
            except ValueError:
                if (isinstance(node.value, ast.Call) and ast.unparse(node.value.func) == "os.path.join"):
                    out[node.targets[0].id] = "/".join(ast.literal_eval(a) for a in node.value.args)
    return out


def _node_call(tree) -> ast.Call:
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and ast.unparse(n.func) == "Node"]
    assert len(calls) == 1, "expected one launch_ros Node"
    return calls[0]


def test_launch_file_parses_and_has_generate_launch_description():
    tree = _tree()
    assert any(isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description" for n in tree.body)
    imports = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == "launch_ros.actions"
               for a in n.names}
    assert "Node" in imports


def test_it_starts_segman_planner_of_segman_ros_with_the_shared_params_file():
    tree = _tree()
    const = _constants(tree)
    kw = {k.arg: k.value for k in _node_call(tree).keywords}
    resolve = lambda v: const[v.id] if isinstance(v, ast.Name) else ast.literal_eval(v)  # noqa: E731
    package, executable, name = resolve(kw["package"]), resolve(kw["executable"]), resolve(kw["name"])
    # The package is this one, the executable one of its console scripts, the node name the
    # parameter file's key.
    assert package == "segman_ros" == _package_name()
    scripts = {e.name: e.value for e in importlib.metadata.entry_points(group="console_scripts")}
    assert scripts.get(executable) == "segman_ros.ros.node:main"
    assert const["PARAMS_FILE"] == "config/segman.yaml" and (ROOT / const["PARAMS_FILE"]).is_file()
    assert list(yaml.safe_load((ROOT / const["PARAMS_FILE"]).read_text())) == [name]
    # The parameters come from the package's share directory (by default), not the source tree.
    src = ast.unparse(tree)
    assert "get_package_share_directory(PACKAGE)" in src and "PARAMS_FILE" in src
    assert "params_file" in ast.unparse(kw["parameters"])


def _package_name() -> str:
    import xml.etree.ElementTree as ET
    return ET.parse(ROOT / "package.xml").getroot().findtext("name")


def test_setup_py_installs_the_launch_file_config_and_marker(monkeypatch):
    captured = {}
    import setuptools
    monkeypatch.setattr(setuptools, "setup", lambda **kw: captured.update(kw))
    monkeypatch.chdir(ROOT)
    spec = importlib.util.spec_from_file_location("_segman_setup_py", ROOT / "setup.py")
    spec.loader.exec_module(importlib.util.module_from_spec(spec))
    data = {dest: sorted(files) for dest, files in captured["data_files"]}
    assert data["share/segman_ros/launch"] == ["launch/segman_planner.launch.py"]
    assert "config/segman.yaml" in data["share/segman_ros/config"]
    assert data["share/ament_index/resource_index/packages"] == ["resource/segman_ros"]
    assert "segman_planner = segman_ros.ros.node:main" in captured["entry_points"]["console_scripts"]
    # ament_python's convention for `ros2 run`: `setup.py install` puts scripts in lib/<package>.
    assert "install_scripts=$base/lib/segman_ros" in (ROOT / "setup.cfg").read_text()
