"""The package's imports point one way: core <- storage <- ros <- libraries <- tools <- their names.

- ``core`` (model, controller, metrics, simulator ...) knows nothing else of the package, and no ROS.
- ``storage`` (CSV, rosbag2 through rosbags, run folders, share files) knows the core.
- ``ros`` (interface, conversions, nodes) knows storage and core.
- the libraries (``analysis/``, ``launch/``, ``cli/common.py``) know all of those;
- the command-line tools (``cli/<tool>.py``) sit on them, and only their ``python -m`` names
  (``uav_dmpc/<tool>.py``) import them.
"""
import ast
import re
from pathlib import Path

import pytest

from uav_dmpc.tools import TOOLS  # the one list of the tools

PACKAGE = Path(__file__).resolve().parent.parent / 'uav_dmpc'

RANK = {'core': 0, 'storage': 1, 'ros': 2, 'library': 3, 'tool': 4, 'entry': 5}


def layer(module: str) -> str:
    """'uav_dmpc.ros.interface' -> 'ros'; 'uav_dmpc.cli.sim' -> 'tool'; 'uav_dmpc.sim' -> 'entry'."""
    parts = module.split('.')
    if parts[1] in ('core', 'storage', 'ros'):
        return parts[1]
    if parts[1] in ('analysis', 'launch'):
        return 'library'
    if parts[1] == 'cli':
        if len(parts) == 2 or parts[2] in ('common', '__init__'):
            return 'library'
        assert parts[2] in TOOLS, f'{module}: a module of cli/ is a tool of uav_dmpc/tools.py or common'
        return 'tool'
    if parts[1] in TOOLS:
        return 'entry'
    assert parts[1] in ('tools', '__init__'), f'{module} is in no layer: add it to test_layers.py and README'
    return 'library'


def modules():
    for path in sorted(PACKAGE.rglob('*.py')):
        rel = path.relative_to(PACKAGE.parent).with_suffix('')
        yield '.'.join(rel.parts), path


def imported(module: str, path: Path):
    """The uav_dmpc modules ``module`` imports, anywhere in the file (lazy imports count)."""
    package = module.rsplit('.', 1)[0] if path.name != '__init__.py' else module
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')[:len(package.split('.')) - node.level + 1]
                names = ['.'.join(base + ([node.module] if node.module else []))]
            else:
                names = [node.module or '']
        else:
            continue
        for name in names:
            if name == 'uav_dmpc' or name.startswith('uav_dmpc.'):
                yield name, node.lineno


ALL = list(modules())


def test_every_module_has_a_layer():
    assert len(ALL) > 30
    for module, _ in ALL:
        if module != 'uav_dmpc.__init__':
            layer(module)


@pytest.mark.parametrize('module, path', ALL, ids=[m for m, _ in ALL])
def test_imports_point_down(module, path):
    if module == 'uav_dmpc.__init__':
        return
    own = RANK[layer(module)]
    for name, line in imported(module, path):
        if name == 'uav_dmpc':
            continue
        target = layer(name)
        assert RANK[target] <= own, f'{path}:{line} imports {name} ({target}) from the {layer(module)} layer'
        if target == 'tool':   # a tool is imported by its python -m name only
            assert module == f'uav_dmpc.{name.split(".")[2]}', f'{path}:{line} imports the tool {name}'


@pytest.mark.parametrize('name', sorted(TOOLS))
def test_a_tools_python_m_name_only_runs_it(name):
    tree = ast.parse((PACKAGE / f'{name}.py').read_text())
    imports = [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    # the package's stop handler for the import, then the tool's main()
    assert [(n.module, n.level, [a.name for a in n.names]) for n in imports] == [
        (None, 1, ['exit_on_stop_while_importing']), (f'cli.{name}', 1, ['main'])]
    assert (PACKAGE / 'cli' / f'{name}.py').exists()


def test_core_and_storage_import_no_rclpy():
    checked = 0
    for module, path in ALL:
        if module == 'uav_dmpc.__init__' or layer(module) not in ('core', 'storage'):
            continue
        checked += 1
        tree = ast.parse(path.read_text())
        roots = {a.name.split('.')[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        roots |= {(n.module or '').split('.')[0] for n in ast.walk(tree)
                  if isinstance(n, ast.ImportFrom) and not n.level}
        assert not roots & {'rclpy', 'rosidl_runtime_py', 'uav_dmpc_msgs', 'std_msgs', 'geometry_msgs'}, path
    assert checked > 15


# the tools that are ROS nodes or talk to a live graph, and bringup's supervisor
ROS_TOOLS = {'uav_dmpc.cli.bringup', 'uav_dmpc.launch.supervisor', 'uav_dmpc.cli.replay', 'uav_dmpc.cli.topic',
             'uav_dmpc.cli.command'}


def rclpy_uses(path: Path):
    """Lines where ``path`` imports rclpy: import statements, importlib.import_module('rclpy...'), __import__."""
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names = [node.module or '']
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) and \
                isinstance(node.args[0].value, str) and (
                    (isinstance(node.func, ast.Attribute) and node.func.attr == 'import_module') or
                    (isinstance(node.func, ast.Name) and node.func.id in ('__import__', 'import_module'))):
            names = [node.args[0].value]
        if any(n == 'rclpy' or n.startswith('rclpy.') for n in names):
            yield node.lineno


def test_no_module_outside_ros_and_the_ros_tools_imports_rclpy():
    # issue 18: the offline tools (sim, plot, report, export, evaluate, ...) and the libraries under them
    # never load the ROS runtime, however they would import it
    for module, path in ALL:
        if module.split('.')[1] == 'ros' or module in ROS_TOOLS:
            continue
        lines = list(rclpy_uses(path))
        assert not lines, f'{path}:{lines[0]} imports rclpy outside ros/ and the ROS tools {sorted(ROS_TOOLS)}'


def test_the_rclpy_check_sees_every_way_to_import_it(tmp_path):
    probe = tmp_path / 'probe.py'
    for line in ('import rclpy', 'from rclpy.qos import QoSProfile', 'import rclpy.node as n',
                 "importlib.import_module('rclpy.qos')", "__import__('rclpy')"):
        probe.write_text(f'import importlib\n\n\ndef f():\n    {line}\n')
        assert list(rclpy_uses(probe)) == [5], line
    probe.write_text('"""no rclpy needed"""\nimport rosbags\n')
    assert not list(rclpy_uses(probe))


def test_no_import_cycle():
    # within a layer as across: a module's imports (lazy ones too) never lead back to it
    known = {m for m, _ in ALL}
    graph = {}
    for module, path in ALL:
        targets = set()
        typing_only = set()      # imports under `if TYPE_CHECKING:` are never executed
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.If) and getattr(node.test, 'id', getattr(node.test, 'attr', '')) == 'TYPE_CHECKING':
                typing_only |= set(range(node.lineno, max(n.end_lineno or n.lineno for n in node.body) + 1))
        for name, line in imported(module, path):
            if line in typing_only:
                continue
            while name not in known and '.' in name:     # 'uav_dmpc.core.config.load_config' -> the module
                name = name.rsplit('.', 1)[0]
            if name in known and name != module:
                targets.add(name)
        graph[module] = targets
    state = {}

    def visit(m, stack):
        state[m] = 'open'
        for t in sorted(graph[m]):
            if state.get(t) == 'open':
                cycle = stack[stack.index(t):] + [t]
                pytest.fail('import cycle: ' + ' -> '.join(cycle))
            if t not in state:
                visit(t, stack + [t])
        state[m] = 'done'
    for m in sorted(graph):
        if m not in state:
            visit(m, [m])


def test_readme_layout_names_every_module():
    readme = (PACKAGE.parent / 'README.md').read_text()
    layout = readme[readme.index('## Layout'):]
    layout = layout[:layout.index('\n## ', 1)]
    # `cli/{sim,tune}.py` lists cli/sim.py and cli/tune.py
    layout += ' '.join(f'{m[1]}{name}{m[3]}' for m in re.finditer(r'([\w/]*)\{([\w,]+)\}([\w.]*)', layout)
                       for name in m[2].split(','))
    for module, path in ALL:
        parts = module.split('.')[1:]
        if parts[-1] == '__init__' or (len(parts) == 1 and parts[0] in TOOLS):   # the tools' names: cli/ lists them
            continue
        if len(parts) == 2:
            assert f'{parts[0]}/{parts[1]}.py' in layout, f'README layout does not list {path}'
        else:
            assert re.search(rf'\b{parts[0]}\b', layout), f'README layout does not list {path}'


def test_the_installed_console_scripts_are_the_one_tool_list():
    # issue 18 item 6: uav_dmpc/tools.py names the tools and nodes once; setup.py installs exactly those
    from importlib.metadata import entry_points

    from uav_dmpc.tools import NODES, console_scripts
    installed = {e.name: e.value for e in entry_points(group='console_scripts') if e.value.startswith('uav_dmpc.')}
    assert installed == dict(line.split(' = ') for line in console_scripts())
    assert set(installed) == set(TOOLS) | set(NODES)
    for name in TOOLS:
        assert (PACKAGE / f'{name}.py').exists() and (PACKAGE / 'cli' / f'{name}.py').exists(), name
