"""The processor this process runs on, read from ``/proc/cpuinfo`` (standard library only).

One parse (:func:`cpu_info`), the vendors' family/model → microarchitecture tables
(:func:`microarchitecture`) and the one-line description a result records
(:func:`cpu_description`); the benchmarks' provenance and the repeatability report use these.
"""

from __future__ import annotations

import platform
from pathlib import Path

CPUINFO = Path("/proc/cpuinfo")

#: AMD family (decimal) → ordered (first model, last model, microarchitecture) ranges, from
#: AMD's processor programming references (family 17h = 23, 19h = 25, 1Ah = 26).
AMD_MODELS: dict[int, tuple[tuple[int, int, str], ...]] = {
    23: (
        (0x00, 0x0F, 'Zen / Zen+ ("Naples", "Summit/Pinnacle Ridge")'),
        (0x10, 0x2F, 'Zen / Zen+ ("Raven Ridge", "Picasso")'),
        (0x30, 0x3F, 'Zen 2 ("Rome")'),
        (0x40, 0xFF, "Zen 2"),
    ),
    25: (
        (0x00, 0x0F, 'Zen 3 ("Milan")'),
        (0x10, 0x1F, 'Zen 4 ("Genoa")'),
        (0x20, 0x2F, 'Zen 3 ("Vermeer")'),
        (0x30, 0x5F, "Zen 3 / Zen 3+"),
        (0x60, 0x7F, 'Zen 4 ("Raphael", "Phoenix")'),
        (0xA0, 0xAF, 'Zen 4c ("Bergamo", "Siena")'),
    ),
    26: (
        (0x00, 0x0F, 'Zen 5 ("Turin")'),
        (0x10, 0x1F, 'Zen 5c ("Turin Dense")'),
        (0x40, 0x4F, 'Zen 5 ("Granite Ridge")'),
        (0x00, 0xFF, "Zen 5"),
    ),
}

#: Family 26 (1Ah) model ranges whose cores have the full 512-bit FP datapath (the server and
#: desktop parts); the mobile parts execute 512-bit instructions on a 256-bit datapath.
ZEN5_FP512 = ((0x00, 0x1F), (0x40, 0x4F))

#: Intel family 6 server/desktop models seen in this project's history.
INTEL_MODELS: dict[int, str] = {
    85: "Skylake-SP / Cascade Lake",
    106: "Ice Lake-SP",
    143: "Sapphire Rapids",
    207: "Emerald Rapids",
    79: "Broadwell",
    63: "Haswell",
}


def cpu_info(text: str | None = None) -> dict[str, str]:
    """The first processor's ``/proc/cpuinfo`` fields (vendor_id, cpu family, model, flags…).

    ``text`` is the file's content (None: read it); ``{}`` where there is no such file.
    """
    if text is None:
        try:
            text = CPUINFO.read_text(encoding="utf-8")
        except OSError:
            return {}
    info: dict[str, str] = {}
    for line in text.splitlines():
        if not line.strip():
            break  # the first processor is enough
        key, _, value = line.partition(":")
        info[key.strip()] = value.strip()
    return info


def zen5_full_width(model: int) -> bool:
    """Whether a family 26 (Zen 5) ``model`` has the 512-bit FP datapath."""
    return any(first <= model <= last for first, last in ZEN5_FP512)


def microarchitecture(vendor: str, family: int, model: int) -> str:
    """The microarchitecture of a vendor's family/model, or a plain "unknown (…)"."""
    if vendor == "AuthenticAMD":
        for first, last, name in AMD_MODELS.get(family, ()):
            if first <= model <= last:
                return name
    if vendor == "GenuineIntel" and family == 6 and model in INTEL_MODELS:
        return INTEL_MODELS[model]
    return f"unknown microarchitecture (vendor {vendor or '?'}, family {family}, model {model})"


def cpu_description(text: str | None = None) -> str:
    """The processor in one line: its model name, vendor, family and model as
    ``/proc/cpuinfo`` gives them (the platform's name where there is no such file)."""
    fields = cpu_info(text)
    name = fields.get("model name") or platform.processor() or platform.machine()
    if "cpu family" not in fields:
        return name
    vendor = fields.get("vendor_id", "?")
    return f"{name} ({vendor}, family {fields['cpu family']} model {fields.get('model', '?')})"
