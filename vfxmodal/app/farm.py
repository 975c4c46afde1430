"""A shot as an Open Job Description job: the analysis once into a shared cache, then frame chunks.

The template (``jobtemplate-2023-09``, what AWS Deadline Cloud runs and ``openjd run`` runs locally)
has two steps: ``Analysis`` runs ``vfxmodal prepare`` (every shot-level node into the cache), and
``Render``, which depends on it, has one task per chunk of frames, ``vfxmodal render SHOT --frames
A-B --skip-existing`` (the last chunk ends at the last frame when the range does not divide evenly).
The shot file, the cache folder, the vfxmodal command and every ``${VARIABLE}`` the shot uses are job
parameters, so the same template runs on any farm's paths.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
from pathlib import Path

import yaml

from vfxmodal.errors import ParameterError

_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")
SPEC = "jobtemplate-2023-09"


def chunks(frames: list[int], size: int) -> list[str]:
    """Consecutive frame ranges of at most ``size`` frames covering ``frames`` (sorted, distinct)."""
    if size < 1:
        raise ParameterError(f"--chunk: expected at least 1 frame per task, got {size}")
    out, run = [], []
    for f in sorted(set(frames)):
        if run and (f != run[-1] + 1 or len(run) == size):
            out.append(run)
            run = []
        run.append(f)
    if run:
        out.append(run)
    return [f"{r[0]}-{r[-1]}" if len(r) > 1 else f"{r[0]}" for r in out]


def shot_variables(shot_path: str | os.PathLike) -> list[str]:
    """The ``${VARIABLE}`` names a shot file uses, in order of appearance."""
    names: list[str] = []
    for m in _VAR.finditer(Path(shot_path).read_text()):
        if m.group(1) not in names:
            names.append(m.group(1))
    return names


def vfxmodal_command() -> str:
    """The vfxmodal executable beside this interpreter (a farm may override the job parameter)."""
    here = Path(sys.executable).parent / "vfxmodal"
    return str(here) if here.exists() else shutil.which("vfxmodal") or "vfxmodal"


def job_template(
    shot_path: str | os.PathLike,
    shot_name: str,
    frames: list[int],
    chunk: int,
    cache_dir: str | os.PathLike,
    job_path: str | os.PathLike,
    *,
    sets: list[str] | None = None,
    variables: dict[str, str] | None = None,
) -> dict:
    """The Open Job Description template of a shot (a dict; ``yaml.safe_dump`` it).

    Path parameters default to paths relative to ``job_path``'s folder (OpenJD joins them to it).
    """
    shot_path = Path(shot_path).resolve()
    folder = Path(job_path).resolve().parent

    def default(p) -> dict:
        # OpenJD joins a PATH default to the template's folder and refuses one that walks up out of
        # it: outside it, the path is a parameter to give at submission (-p Shot=...)
        r = os.path.relpath(Path(p).resolve(), folder)
        return {} if r == ".." or r.startswith(".." + os.sep) else {"default": r}

    names = shot_variables(shot_path)
    values = {**{n: os.environ.get(n, "") for n in names}, **(variables or {})}
    params: list[dict] = [
        {
            "name": "Shot",
            "type": "PATH",
            "objectType": "FILE",
            "dataFlow": "IN",
            **default(shot_path),
            "description": "the shot file",
        },
        {
            "name": "Cache",
            "type": "PATH",
            "objectType": "DIRECTORY",
            "dataFlow": "INOUT",
            **default(cache_dir),
            "description": "the analysis cache, on storage every worker reads",
        },
        {"name": "Vfxmodal", "type": "STRING", "default": vfxmodal_command(), "description": "the vfxmodal command"},
    ]
    for n in names:
        params.append(
            {"name": n, "type": "STRING", "default": values.get(n, ""), "description": f"${{{n}}} of the shot"}
        )
    extra = [a for s in sets or [] for a in ("--set", s)]
    shot_args = ["{{Param.Shot}}", "--cache", "{{Param.Cache}}", *extra]
    env = [{"name": "ShotVariables", "variables": {n: f"{{{{Param.{n}}}}}" for n in names}}] if names else []

    def step(name: str, args: list[str], **more) -> dict:
        out = {"name": name, "script": {"actions": {"onRun": {"command": "{{Param.Vfxmodal}}", "args": args}}}}
        if env:
            out["stepEnvironments"] = [dict(e, variables=dict(e["variables"])) for e in env]  # no YAML aliases
        out.update(more)
        return out

    return {
        "specificationVersion": SPEC,
        "name": f"vfxmodal {shot_name}",
        "parameterDefinitions": params,
        "steps": [
            step("Analysis", ["prepare", *shot_args]),
            step(
                "Render",
                ["render", *shot_args, "--frames", "{{Task.Param.Frames}}", "--skip-existing"],
                dependencies=[{"dependsOn": "Analysis"}],
                parameterSpace={
                    "taskParameterDefinitions": [{"name": "Frames", "type": "STRING", "range": chunks(frames, chunk)}]
                },
            ),
        ],
    }


def write_job(path: str | os.PathLike, template: dict) -> None:
    from vfxmodal.io.atomic import atomic_write

    text = "# An Open Job Description job of a vfxmodal shot: `openjd check` it, `openjd run` it, submit it.\n"
    text += yaml.safe_dump(template, sort_keys=False, width=120)
    with atomic_write(path) as tmp:
        Path(tmp).write_text(text)
