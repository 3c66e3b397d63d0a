"""What a device inventory says about one thing it checked (``cell doctor`` prints these)."""

from dataclasses import dataclass


@dataclass(frozen=True)
class Finding:
    """One inventory check: ``name`` (what was checked), whether it passed, what was
    found (``detail``) and, when it failed, what to do about it (``fix``)."""

    name: str
    ok: bool
    detail: str
    fix: str = ""

    def line(self) -> str:
        """One printable line, e.g. ``[ok] libk4a: /usr/lib/libk4a.so.1.4``."""
        text = f"[{'ok' if self.ok else 'FAIL'}] {self.name}: {self.detail}"
        return text if self.ok or not self.fix else f"{text}\n      fix: {self.fix}"
