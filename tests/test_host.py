"""``drivetune.host``: one parse of ``/proc/cpuinfo``, the machine named from family/model, and
the one-line description the benchmarks and the reports record."""

from __future__ import annotations

import pytest

from drivetune import host

CPUINFO = (
    "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 25\nmodel\t\t: 17\n"
    "model name\t: AMD EPYC 9R14 96-Core Processor\nflags\t\t: fpu avx2 fma avx512f\n\n"
    "processor\t: 1\nvendor_id\t: GenuineIntel\ncpu family\t: 6\nmodel\t\t: 85\n"
)


def test_cpu_info_reads_the_first_processor_only() -> None:
    info = host.cpu_info(CPUINFO)
    assert info["vendor_id"] == "AuthenticAMD"
    assert (info["cpu family"], info["model"]) == ("25", "17")
    assert info["flags"].split() == ["fpu", "avx2", "fma", "avx512f"]
    assert info["processor"] == "0"


def test_the_description_names_model_vendor_family_and_model() -> None:
    assert host.cpu_description(CPUINFO) == (
        "AMD EPYC 9R14 96-Core Processor (AuthenticAMD, family 25 model 17)"
    )
    assert host.cpu_description("model name\t: Some ARM core\n") == "Some ARM core"


def test_the_benchmarks_and_the_report_use_the_one_description() -> None:
    from bench import provenance
    from drivetune.reports.repeatability import analysis

    assert analysis.cpu_description is host.cpu_description
    assert provenance.cpu_info is host.cpu_info
    assert provenance.microarchitecture is host.microarchitecture


@pytest.mark.parametrize(
    ("vendor", "family", "model", "expected"),
    [
        ("AuthenticAMD", 26, 2, 'Zen 5 ("Turin")'),  # this session's machine: AVX-512
        ("AuthenticAMD", 25, 17, 'Zen 4 ("Genoa")'),  # the machine of session 4's figures
        ("AuthenticAMD", 25, 1, 'Zen 3 ("Milan")'),  # the machine of the older engine figures
        ("AuthenticAMD", 25, 0x61, 'Zen 4 ("Raphael", "Phoenix")'),
        ("AuthenticAMD", 26, 0x24, "Zen 5"),  # a mobile part: no codename claimed
        ("AuthenticAMD", 23, 0x31, 'Zen 2 ("Rome")'),
        ("GenuineIntel", 6, 85, "Skylake-SP / Cascade Lake"),
    ],
)
def test_the_microarchitecture_comes_from_family_and_model(vendor, family, model, expected):
    assert host.microarchitecture(vendor, family, model) == expected


@pytest.mark.parametrize(
    ("model", "full_width"), [(2, True), (0x11, True), (0x44, True), (0x24, False)]
)
def test_zen5_full_width_datapath_by_model(model: int, full_width: bool) -> None:
    assert host.zen5_full_width(model) is full_width


def test_an_unknown_cpu_is_called_unknown_not_guessed() -> None:
    name = host.microarchitecture("GenuineIntel", 6, 1)
    assert name.startswith("unknown") and "family 6, model 1" in name
