"""What a run did, in words (``simulate`` returns it; the CLI prints ``lines()``)."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass
class RunSummary:
    """scene, particle counts, n_steps (all steps of the run, including those before a resume),
    t_end reached, wall and time-stepping seconds, particle-steps/s, reallocations, neighbour builds,
    output paths, the scene's validation figures (or None), why the run stopped early (or None),
    notes (validation skipped, resumed from step ...); compile_time: seconds JAX spent compiling during
    the run (``compile_timer``), compute_compile_time: the part of them inside ``compute_time`` (the
    step chunks), so ``compute_time - compute_compile_time`` is the time stepping alone."""

    scene: str
    n_particles: int
    n_fluid: int
    n_steps: int
    t_end: float
    wall_time: float
    compute_time: float
    particle_steps_per_s: float
    n_reallocations: int
    n_neighbor_builds: int
    h5_path: str
    png_path: str | None
    validation: dict | None
    stopped: str | None = None
    notes: list = dataclasses.field(default_factory=list)
    dt_min: float = float("nan")
    dt_max: float = float("nan")
    compile_time: float = 0.0
    compute_compile_time: float = 0.0

    @property
    def stepping_time(self) -> float:
        """Seconds of time stepping without the compilation inside it."""
        return max(self.compute_time - self.compute_compile_time, 0.0)

    def lines(self) -> list[str]:
        out = [f"scene {self.scene}: {self.n_particles} particles ({self.n_fluid} fluid), {self.n_steps} steps "
               f"to t = {self.t_end:.4g} (dt {self.dt_min:.3g} .. {self.dt_max:.3g})",
               f"wall time {self.wall_time:.1f} s (time stepping {self.compute_time:.1f} s, of which compiling "
               f"{self.compute_compile_time:.1f} s; compiling in all {self.compile_time:.1f} s), "
               f"{self.particle_steps_per_s / 1e6:.3f} M particle-steps/s, {self.n_neighbor_builds} neighbour builds, "
               f"{self.n_reallocations} reallocations",
               f"results: {self.h5_path}" + (f", picture: {self.png_path}" if self.png_path else "")]
        out += list(self.notes)
        if self.validation:
            out.append("validation: " + ", ".join(f"{k} = {_fmt(v)}" for k, v in self.validation.items()
                                                 if isinstance(v, (int, float))))
        if self.stopped:
            out.append(f"STOPPED: {self.stopped}")
        return out


def _fmt(v):
    return f"{v:.4g}" if isinstance(v, float) else str(v)
