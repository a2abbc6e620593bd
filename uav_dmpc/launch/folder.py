"""A bringup's run folder: the CSVs, config.yaml, the params files, logs/ and (by default) bag/."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..core.parameters import to_parameters
from ..storage.runs import ensure_output_dir, new_run_dir, write_config
from .plan import RunPlan


@dataclass(frozen=True)
class RunFolder:
    out: Path
    bag: Path | None      # None: not recorded
    log_dir: Path

    @classmethod
    def create(cls, plan: RunPlan) -> RunFolder:
        """Make the folders of a checked plan (plan_run has refused an existing bag already)."""
        ns = plan.ns
        out = ensure_output_dir(ns.out) if ns.out else new_run_dir('bringup')
        bag = None if ns.no_record else Path(ns.record) if ns.record else out / 'bag'
        if bag is not None:
            ensure_output_dir(bag.parent)
        log_dir = ensure_output_dir(Path(ns.log_dir) if ns.log_dir else out / 'logs')
        return cls(out, bag, log_dir)

    def write_config(self, plan: RunPlan) -> Path:
        """config.yaml (the run as an input file) and params.yaml (every node's parameters); the latter's path."""
        write_config(plan.cfg, self.out)
        path = self.out / 'params.yaml'
        text = yaml.safe_dump({'/**': {'ros__parameters': to_parameters(plan.cfg)}}, sort_keys=False,
                              default_flow_style=None, width=10 ** 6)
        path.write_text(f'# ROS 2 parameters of the run of {plan.cfg.source}\n{text}')
        return path

    def write_group_parameters(self, plan: RunPlan, label: str, nodes: dict[str, dict[str, Any]]) -> Path:
        """A group's params file (params-LABEL.yaml): one section per node, its name to its own parameters."""
        path = self.out / f'params-{label}.yaml'
        prefix = '' if plan.namespace == '/' else plan.namespace

        def typed(value: Any) -> Any:   # the -p form writes booleans as text
            return {'true': True, 'false': False}.get(value, value) if isinstance(value, str) else value
        sections = {f'{prefix}/{name}': {'ros__parameters': {k: typed(v) for k, v in params.items()}}
                    for name, params in nodes.items()}
        text = yaml.safe_dump(sections, sort_keys=False, default_flow_style=None, width=10 ** 6)
        path.write_text(f'# ROS 2 parameters of the nodes {", ".join(nodes)} (one process)\n{text}')
        return path
