"""A real ``drivetune serve`` against inputs a hostile or careless client sends (issue 27):
every one answers 4xx problem+json, none a 500 or a traceback in the log; and the requests a
web page of another site can make (simple cross-origin writes, DNS rebinding) are refused."""

from __future__ import annotations

import json
import socket
from collections.abc import Iterator

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.checks import not_a_server_error

from drivetune.jobs.models import TERMINAL_STUDY_STATUSES
from drivetune.service.api import create_app
from tests.helpers.service import API, PROBLEM_JSON
from testsupport.process import ServeProcess

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]

STUDY = {
    "problem": {"structure": 1},
    "optimizer": {"name": "random"},
    "budget": {"max_evals": 100},
    "runs": 1,
}


@pytest.fixture(scope="module")
def serve(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServeProcess]:
    """``serve`` with no workers (studies stay queued), open writes, the default hosts."""
    server = ServeProcess(
        tmp_path_factory.mktemp("hostile"),
        workers=0,
        env={"DRIVETUNE_API_TOKEN": "", "DRIVETUNE_ALLOWED_HOSTS": ""},
    )
    server.start()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="module")
def http(serve: ServeProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=serve.url or "", timeout=30.0) as client:
        yield client


def _problem(response: httpx.Response, status: int) -> dict:
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith(PROBLEM_JSON), response.headers
    body = response.json()
    assert body["status"] == status and body["title"]
    return body


def _post_json_text(http: httpx.Client, text: str, **headers: str) -> httpx.Response:
    return http.post(
        f"{API}/studies",
        content=text.encode("utf-8"),
        headers={"Content-Type": "application/json", **headers},
    )


def _nested(depth: int) -> str:
    return '{"a":' * depth + "1" + "}" * depth


def _study_text(problem: str, **fields: str) -> str:
    extra = "".join(f',"{name}":{value}' for name, value in fields.items())
    return (
        f'{{"problem":{problem},"optimizer":{{"name":"random"}},'
        f'"budget":{{"max_evals":100}},"runs":1{extra}}}'
    )


def _assert_no_traceback(serve: ServeProcess) -> None:
    assert "Traceback" not in serve.log and "internal error" not in serve.log, serve.log[-3000:]


def test_a_huge_integer_is_a_422_naming_the_field(serve: ServeProcess, http: httpx.Client) -> None:
    body = _problem(
        _post_json_text(http, _study_text('{"structure":1,"plant":{"T1":' + "9" * 401 + "}}")),
        422,
    )
    assert "plant.T1" in body["detail"] and "finite" in body["detail"]
    _assert_no_traceback(serve)


def test_a_lone_surrogate_in_a_nested_key_is_a_400(serve: ServeProcess, http: httpx.Client) -> None:
    body = _problem(
        _post_json_text(http, _study_text('{"structure":1,"plant":{"\\udfff":1}}')), 400
    )
    assert "problem.plant" in body["detail"] and "surrogate" in body["detail"]
    body = _problem(_post_json_text(http, _study_text('{"structure":1}', name='"\\ud800x"')), 400)
    assert "name" in body["detail"]
    _assert_no_traceback(serve)


@pytest.mark.parametrize("depth", [40, 500, 900, 100_000])
def test_deep_nesting_is_a_400(serve: ServeProcess, http: httpx.Client, depth: int) -> None:
    text = _study_text('{"structure":1,"plant":' + _nested(depth) + "}")
    assert "nested deeper than 32" in _problem(_post_json_text(http, text), 400)["detail"]
    _assert_no_traceback(serve)


def test_nesting_within_the_body_limit_but_deep_in_the_problem_is_a_422(
    http: httpx.Client,
) -> None:
    text = _study_text('{"structure":1,"plant":' + _nested(12) + "}")
    assert "nested at most 8" in _problem(_post_json_text(http, text), 422)["detail"]


def test_duplicate_keys_are_a_400_and_nothing_is_written(http: httpx.Client) -> None:
    before = http.get(f"{API}/studies").json()["items"]
    text = _study_text('{"structure":1}', runs="1").replace('"runs":1,', '"runs":100000,', 1)
    assert text.count('"runs"') == 2
    body = _problem(_post_json_text(http, text), 400)
    assert "duplicate key 'runs'" in body["detail"]
    nested = _study_text('{"structure":1,"plant":{"T1":0.2,"T1":0.3}}')
    assert "duplicate key 'T1'" in _problem(_post_json_text(http, nested), 400)["detail"]
    assert http.get(f"{API}/studies").json()["items"] == before


@pytest.mark.parametrize(
    "name", ["bell\x07", "line\nbreak", "tab\there", "\u202egnp.exe", "iso\u2066late", "ls\u2028"]
)
def test_control_and_bidi_characters_in_a_name_are_a_422(http: httpx.Client, name: str) -> None:
    body = _problem(http.post(f"{API}/studies", json={**STUDY, "name": name}), 422)
    assert body["errors"][0]["loc"] == ["body", "name"]
    assert f"U+{ord(next(c for c in name if not c.isalnum())):04X}" in body["detail"]


def test_ordinary_unicode_names_are_kept(http: httpx.Client) -> None:
    name = "Läufer 3 · θ-sweep 🚀 (ZWJ 👩\u200d🔬)"
    created = http.post(f"{API}/studies", json={**STUDY, "name": name})
    assert created.status_code == 202, created.text
    assert http.get(f"{API}/studies/{created.json()['id']}").json()["name"] == name


def _raw_exchange(serve: ServeProcess, request: bytes) -> bytes:
    url = httpx.URL(serve.url or "")
    with socket.create_connection((url.host, url.port or 80), timeout=30) as connection:
        try:
            connection.sendall(request)
        except (BrokenPipeError, ConnectionResetError):  # refused before all of it was sent
            pass
        chunks = []
        while chunk := connection.recv(65536):
            chunks.append(chunk)
    return b"".join(chunks)


def _status_and_body(answer: bytes) -> tuple[int, dict]:
    head, _, body = answer.partition(b"\r\n\r\n")
    assert b"application/problem+json" in head, head
    return int(head.split(b" ", 2)[1]), json.loads(body)


def test_a_one_megabyte_header_is_a_431(serve: ServeProcess) -> None:
    request = b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: " + b"a" * 1_048_576
    status, body = _status_and_body(_raw_exchange(serve, request + b"\r\n\r\n"))
    assert status == 431 and "larger than 65536 bytes" in body["detail"]


def test_twenty_thousand_headers_are_a_431(serve: ServeProcess) -> None:
    headers = b"".join(b"X-%d: 1\r\n" % i for i in range(20_000))
    request = b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n" + headers + b"\r\n"
    status, _ = _status_and_body(_raw_exchange(serve, request))
    assert status == 431
    few = b"".join(b"X-%d: 1\r\n" % i for i in range(150))  # 150 lines in 1.4 kB
    status, body = _status_and_body(
        _raw_exchange(serve, b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n" + few + b"\r\n")
    )
    assert status == 431 and "more than 100 header lines" in body["detail"]


def test_a_head_just_within_the_limits_is_served(serve: ServeProcess, http: httpx.Client) -> None:
    headers = {f"X-{i}": "v" * 500 for i in range(90)}  # 90 headers, ~46 kB
    assert http.get("/healthz", headers=headers).status_code == 200
    assert http.get("/healthz").status_code == 200  # and the server is fine afterwards


# --- cross-site requests, as a browser page of another site would make them ---------------


def _queued_study(http: httpx.Client) -> int:
    created = http.post(f"{API}/studies", json=STUDY)
    assert created.status_code == 202, created.text
    return created.json()["id"]


def test_a_simple_cross_origin_cancel_is_refused(http: httpx.Client) -> None:
    study_id = _queued_study(http)
    # fetch(url, {method: "POST", mode: "no-cors", body: "x"}) from http://evil.example
    refused = http.post(
        f"{API}/studies/{study_id}/cancel",
        content=b"x",
        headers={
            "Origin": "http://evil.example",
            "Content-Type": "text/plain;charset=UTF-8",
            "Sec-Fetch-Site": "cross-site",
            "Sec-Fetch-Mode": "no-cors",
        },
    )
    assert _problem(refused, 403)["type"].endswith("cross-site-request")
    # a browser without Fetch Metadata (older ones): Origin alone refuses it
    refused = http.post(
        f"{API}/studies/{study_id}/cancel",
        content=b"x",
        headers={"Origin": "http://evil.example", "Content-Type": "text/plain"},
    )
    _problem(refused, 403)
    # a form post of the page (no Origin check needed: not JSON, no custom header)
    form = http.post(f"{API}/studies/{study_id}/cancel", data={"a": "b"})
    _problem(form, 403)
    assert http.get(f"{API}/studies/{study_id}").json()["status"] not in TERMINAL_STUDY_STATUSES


def test_a_cross_origin_json_write_with_an_origin_is_refused(
    serve: ServeProcess, http: httpx.Client
) -> None:
    """What a page gets through when the browser lacks preflights (or a proxy adds CORS)."""
    before = len(http.get(f"{API}/studies").json()["items"])
    for origin in ("http://evil.example", "null", f"{serve.url}.evil.example"):
        refused = http.post(f"{API}/studies", json=STUDY, headers={"Origin": origin})
        _problem(refused, 403)
    refused = http.post(f"{API}/studies", json=STUDY, headers={"Sec-Fetch-Site": "same-site"})
    _problem(refused, 403)
    assert len(http.get(f"{API}/studies").json()["items"]) == before


def test_the_dashboards_own_writes_pass(serve: ServeProcess, http: httpx.Client) -> None:
    study_id = _queued_study(http)
    same_origin = {
        "Origin": serve.url or "",
        "Sec-Fetch-Site": "same-origin",
        "X-Requested-With": "drivetune-dashboard",
    }
    created = http.post(f"{API}/studies", json=STUDY, headers=same_origin)
    assert created.status_code == 202, created.text
    cancelled = http.post(f"{API}/studies/{study_id}/cancel", headers=same_origin)
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"


def test_a_bodiless_write_without_the_header_is_refused_with_a_reason(http: httpx.Client) -> None:
    study_id = _queued_study(http)
    body = _problem(http.post(f"{API}/studies/{study_id}/cancel"), 403)
    assert "X-Requested-With" in body["detail"]
    cancelled = http.post(f"{API}/studies/{study_id}/cancel", headers={"X-Requested-With": "curl"})
    assert cancelled.status_code == 200


@pytest.mark.parametrize("host", ["evil.example", "evil.example:8000", "127.0.0.1.evil.example"])
def test_a_rebound_host_is_refused_for_reads_and_writes(http: httpx.Client, host: str) -> None:
    assert (
        "DRIVETUNE_ALLOWED_HOSTS"
        in _problem(http.get(f"{API}/studies", headers={"Host": host}), 400)["detail"]
    )
    _problem(http.post(f"{API}/studies", json=STUDY, headers={"Host": host}), 400)
    _problem(http.get("/", headers={"Host": host}), 400)  # the dashboard too


def test_an_empty_or_missing_host_is_refused_but_probes_pass(serve: ServeProcess) -> None:
    status, body = _status_and_body(
        _raw_exchange(serve, b"GET /api/v1/studies HTTP/1.1\r\nHost: \r\nConnection: close\r\n\r\n")
    )
    assert status == 400 and "no Host" in body["detail"]
    status, _ = _status_and_body(_raw_exchange(serve, b"GET /api/v1/studies HTTP/1.0\r\n\r\n"))
    assert status == 400
    probe = _raw_exchange(
        serve, b"GET /healthz HTTP/1.1\r\nHost: 10.1.2.3:8000\r\nConnection: close\r\n\r\n"
    )
    assert probe.startswith(b"HTTP/1.1 200")


@pytest.mark.parametrize("host", ["localhost", "127.0.0.1", "[::1]", "LOCALHOST:8000"])
def test_loopback_names_are_answered(http: httpx.Client, host: str) -> None:
    assert http.get(f"{API}/studies", headers={"Host": host}).status_code == 200


# --- fuzzing: Hypothesis over hostile JSON text, schemathesis over the write routes ---------

_scalars = st.one_of(
    st.integers(min_value=-(10**500), max_value=10**500).map(str),
    st.sampled_from(["1e999", "-1e999", "1e-400", "0.1", "true", "null", '"x"']),
    st.sampled_from(["\\udfff", "\\ud800", "\\udbff\\udbff", "\\u0000", "\\u202e", "ok"]).map(
        lambda text: f'"{text}"'
    ),
)
_keys = st.sampled_from(["T1", "structure", "runs", "a", "\\udfff", "\\ud83d", "name", ""])


@st.composite
def _hostile_json(draw: st.DrawFn) -> str:
    """JSON text with huge numbers, lone surrogates, duplicate keys and deep nesting."""
    kind = draw(st.sampled_from(["scalar", "object", "array", "deep"]))
    if kind == "scalar":
        return draw(_scalars)
    if kind == "deep":
        depth = draw(st.integers(min_value=1, max_value=3000))
        opener, closer = draw(st.sampled_from([('{"a":', "}"), ("[", "]")]))
        return opener * depth + draw(_scalars) + closer * depth
    members = draw(st.lists(st.tuples(_keys, _scalars), min_size=0, max_size=4))
    if kind == "array":
        return "[" + ",".join(value for _, value in members) + "]"
    if members and draw(st.booleans()):
        members.append(members[0])  # a duplicate key
    return "{" + ",".join(f'"{key}":{value}' for key, value in members) + "}"


@st.composite
def _hostile_study(draw: st.DrawFn) -> str:
    fields = {
        "problem": '{"structure":1,"plant":' + draw(_hostile_json()) + "}",
        "optimizer": '{"name":"random","config":' + draw(_hostile_json()) + "}",
        "budget": '{"max_evals":' + draw(_hostile_json()) + "}",
        "runs": draw(_hostile_json()),
        "seed": draw(_hostile_json()),
        "name": draw(_hostile_json()),
    }
    chosen = draw(st.lists(st.sampled_from(sorted(fields)), min_size=1, unique=True))
    return "{" + ",".join(f'"{name}":{fields[name]}' for name in chosen) + "}"


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(text=_hostile_study())
def test_hostile_study_bodies_never_answer_5xx(
    serve: ServeProcess, http: httpx.Client, text: str
) -> None:
    response = _post_json_text(http, text)
    assert response.status_code < 500, (text[:300], response.text)
    if response.status_code >= 400:
        _problem(response, response.status_code)


def test_no_fuzzed_request_left_a_traceback(serve: ServeProcess) -> None:
    _assert_no_traceback(serve)


# The same document the served app has (it does not depend on the database).
served = schemathesis.openapi.from_dict(create_app("sqlite://").openapi())


@(
    served.include(method="POST")
    .exclude(path_regex=r"/(simulate|poles|observer-tradeoff|paper-figures)$")
    .parametrize()
)
@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
def test_write_routes_of_the_real_serve_never_answer_5xx(
    case: schemathesis.Case, serve: ServeProcess
) -> None:
    case.call_and_validate(
        base_url=serve.url,
        headers={"X-Requested-With": "schemathesis"},
        checks=[not_a_server_error],
    )


# --- security headers ------------------------------------------------------------------------


@pytest.mark.parametrize("path", ["/", "/healthz", f"{API}/studies", "/no/such/page"])
def test_every_answer_has_the_security_headers(http: httpx.Client, path: str) -> None:
    response = http.get(path)
    assert response.headers["x-content-type-options"] == "nosniff"
    assert response.headers["x-frame-options"] == "DENY"
    policy = response.headers["content-security-policy"]
    assert "script-src 'self';" in policy and "frame-ancestors 'none'" in policy
    assert "unsafe-eval" not in policy


def test_docs_allow_their_cdn_and_only_their_own_inline_script(http: httpx.Client) -> None:
    import base64
    import hashlib
    import re

    page = http.get("/docs")
    assert page.status_code == 200 and page.headers["x-frame-options"] == "DENY"
    policy = page.headers["content-security-policy"]
    inline = re.findall(rb"<script>(.*?)</script>", page.content, re.DOTALL)
    assert len(inline) == 1
    digest = base64.b64encode(hashlib.sha256(inline[0]).digest()).decode()
    assert f"script-src https://cdn.jsdelivr.net 'sha256-{digest}';" in policy
    assert "'unsafe-inline'" not in policy.split("script-src")[1].split(";")[0]


@pytest.mark.parametrize(
    "raw",
    [
        pytest.param(b'{"name":"\xff"}', id="invalid-utf8"),
        pytest.param('{"problem":{"structure":1}}'.encode("utf-16"), id="utf16"),
        pytest.param('{"problem":{"structure":1}}'.encode("utf-32-le"), id="utf32"),
    ],
)
def test_a_body_that_is_not_utf8_is_a_400_saying_so(
    serve: ServeProcess, http: httpx.Client, raw: bytes
) -> None:
    """RFC 8259 §8.1: JSON exchanged between systems is UTF-8. An invalid byte got a generic
    400 ("There was an error parsing the body") and a UTF-16 or UTF-32 body was decoded."""
    headers = {"Content-Type": "application/json"}
    body = _problem(http.post(f"{API}/studies", content=raw, headers=headers), 400)
    assert "not UTF-8" in body["detail"], body
    _assert_no_traceback(serve)


def test_a_utf8_byte_order_mark_is_ignored(http: httpx.Client) -> None:
    """RFC 8259 §8.1 lets a parser ignore a byte order mark; files get the same rule."""
    response = http.post(
        f"{API}/studies",
        content=b"\xef\xbb\xbf" + json.dumps(STUDY).encode(),
        headers={"Content-Type": "application/json"},
    )
    assert response.status_code == 202, response.text  # accepted, queued
