"""What a run did, per deployment and in all: the summary table and the failures it prints
(``python -m pipeline run``)."""

from __future__ import annotations

from dataclasses import dataclass, field

#: the key of a deployment-level stage's entries in :class:`DeploymentSummary`
DEPLOYMENT = "(deployment)"


def first_line(text: str) -> str:
    return text.strip().splitlines()[0] if text.strip() else ""


@dataclass
class DeploymentSummary:
    """What one deployment's run did. ``ran`` / ``skipped``: stage -> missions (``(deployment)``
    for deployment-level stages); ``failed``: mission -> "stage: reason"."""

    name: str
    descriptor: str
    missions: list[str] = field(default_factory=list)
    ran: dict[str, list[str]] = field(default_factory=dict)
    skipped: dict[str, list[str]] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    stage_s: dict[str, float] = field(default_factory=dict)
    segments: int = 0
    rejects: int = 0
    error: str = ""
    #: the run's log file of the deployment ('' when it never started)
    log_path: str = ""

    @property
    def ok(self) -> bool:
        return not self.error and not self.failed

    def missions_run(self) -> list[str]:
        done = {m for ms in self.ran.values() for m in ms} - {DEPLOYMENT}
        return sorted(done - set(self.failed))

    def missions_skipped(self) -> list[str]:
        return sorted(set(self.missions) - set(self.missions_run()) - set(self.failed))

    def row(self) -> list[str]:
        """The deployment's row of the summary table (:data:`SUMMARY_HEADER`)."""
        if self.error:
            return [self.name, "-", "-", "-", "-", "-", "-", "FAILED"]
        return [self.name, str(len(self.missions)), str(len(self.missions_run())), str(len(self.missions_skipped())),
                str(len(self.failed)), str(self.segments), str(self.rejects),
                f"{sum(self.stage_s.values()):.1f}"]

    def render(self) -> str:
        """What went wrong, and the time per stage (the table row is :meth:`row`)."""
        where = f"; traceback and details in {self.log_path}" if self.log_path else ""
        if self.error:
            return f"  FAILED {self.name} ({self.descriptor}): " + self.error.strip().replace("\n", "\n    ")
        lines = [f"  {self.name}: " + ", ".join(f"{s} {t:.1f} s" for s, t in self.stage_s.items() if t >= 0.05)]
        lines += [f"  FAILED {self.name} {m if m != DEPLOYMENT else '(deployment)'}: {first_line(why)}{where}"
                  for m, why in sorted(self.failed.items())]
        return "\n".join(lines)


SUMMARY_HEADER = ["deployment", "missions", "run", "up to date", "failed", "segments", "rejects", "time (s)"]


def table(header: list[str], rows: list[list[str]]) -> str:
    """A plain-text table: the first column left-aligned, the others right-aligned."""
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def fmt(r: list[str]) -> str:
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))

    return "\n".join([fmt(header), *(fmt(r) for r in rows)])


@dataclass
class RunSummary:
    deployments: list[DeploymentSummary] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return all(d.ok for d in self.deployments)

    def render(self) -> str:
        if not self.deployments:
            return f"no deployment found ({self.seconds:.1f} s)"
        body = [table(SUMMARY_HEADER, [d.row() for d in self.deployments])]
        body += [d.render() for d in self.deployments]
        bad = [d for d in self.deployments if not d.ok]
        if not bad:
            body.append(f"ok: {len(self.deployments)} deployment(s) in {self.seconds:.1f} s")
        else:
            n = sum(len(d.failed) for d in bad)
            body.append(f"FAILED: {len(bad)} of {len(self.deployments)} deployment(s)"
                        + (f", {n} mission stage(s)" if n else "") + f" (above); {self.seconds:.1f} s")
        return "\n".join(body)
