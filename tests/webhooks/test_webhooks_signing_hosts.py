"""Standard Webhooks signatures (the specification's published test vector) and the allowed
hosts of ``DISASM_WEBHOOK_ALLOWED_HOSTS``."""

from __future__ import annotations

import pytest

from app.webhooks.hosts import HostPolicy, UrlRefused
from app.webhooks.signing import SignatureError, new_secret, sign, verify
from disasm_client import verify_webhook

# the test vector of the Standard Webhooks specification
SECRET = "whsec_MfKQ9r8GKYqrTwjUPD8ILPZIo2LaLaSw"
MSG_ID = "msg_p5jXN8AQM9LWM0D4loKWxJek"
TS = 1614265330
BODY = b'{"test": 2432232314}'
SIGNATURE = "v1,g0hM9SsE+OTPJTGt/tmIKtSyZlE3uFJELVlNIOLJ1OE="


def test_the_specification_test_vector_reproduces() -> None:
    assert sign(SECRET, MSG_ID, TS, BODY) == SIGNATURE
    headers = {"webhook-id": MSG_ID, "webhook-timestamp": str(TS), "webhook-signature": SIGNATURE}
    assert verify(SECRET, headers, BODY, now=TS + 10) == MSG_ID
    # the client's receiver helper takes any header-name case
    mixed = {"Webhook-Id": MSG_ID, "Webhook-Timestamp": str(TS), "Webhook-Signature": SIGNATURE}
    with pytest.raises(SignatureError, match="tolerance"):  # the vector is from 2021
        verify_webhook(SECRET, mixed, BODY)


def test_tampering_replay_and_rotation() -> None:
    headers = {"webhook-id": MSG_ID, "webhook-timestamp": str(TS), "webhook-signature": SIGNATURE}
    with pytest.raises(SignatureError, match="no signature matches"):
        verify(SECRET, headers, BODY + b" ", now=TS)
    with pytest.raises(SignatureError, match="no signature matches"):
        verify(SECRET, {**headers, "webhook-id": "msg_other"}, BODY, now=TS)
    with pytest.raises(SignatureError, match="tolerance"):
        verify(SECRET, headers, BODY, now=TS + 301)
    with pytest.raises(SignatureError, match="missing header webhook-signature"):
        verify(SECRET, {k: v for k, v in headers.items() if k != "webhook-signature"}, BODY, now=TS)
    other = new_secret()
    assert other.startswith("whsec_") and other != new_secret()
    rotated = {**headers, "webhook-signature": f"{sign(other, MSG_ID, TS, BODY)} {SIGNATURE}"}
    assert verify(SECRET, rotated, BODY, now=TS) == MSG_ID  # any of several signatures may match
    with pytest.raises(ValueError, match="whsec_"):
        sign("not-a-secret", MSG_ID, TS, BODY)


@pytest.mark.parametrize(
    ("setting", "url", "ok"),
    [
        ("", "https://mes.example.com/hook", True),
        ("", "http://93.184.216.34:8080/x", True),
        ("", "http://localhost:9000/x", False),
        ("", "http://127.0.0.1/x", False),
        ("", "http://10.1.2.3/x", False),
        ("", "http://[::1]/x", False),
        ("", "http://169.254.169.254/latest", False),  # cloud metadata: link-local
        ("", "ftp://mes.example.com/x", False),
        ("", "https://user:pw@mes.example.com/x", False),
        ("", "https:///nohost", False),
        ("", "http://mes.example.com:99999/x", False),
        ("mes.example.com", "https://MES.example.com/h", True),
        ("mes.example.com", "https://evil.example.com/h", False),
        ("*.plant.local", "https://mes.plant.local/h", True),
        ("*.plant.local", "https://plant.local/h", False),
        ("*.plant.local", "https://mes.plant.local.evil.com/h", False),
        ("10.1.0.0/16, 127.0.0.1", "http://10.1.200.7/h", True),
        ("10.1.0.0/16, 127.0.0.1", "http://127.0.0.1:8000/h", True),
        ("10.1.0.0/16, 127.0.0.1", "http://10.2.0.1/h", False),
        ("::1", "http://[::1]:81/h", True),
    ],
)
def test_allowed_hosts(setting: str, url: str, ok: bool) -> None:
    policy = HostPolicy.parse(setting)
    if ok:
        assert policy.check(url)
    else:
        with pytest.raises(UrlRefused):
            policy.check(url)
