"""Which hosts webhooks may call (``DISASM_WEBHOOK_ALLOWED_HOSTS``).

Only ``http`` and ``https`` URLs with a host are taken. With an allow-list, the URL's host must
match an entry: a name (case-insensitive), a ``*.example.com`` wildcard (sub-domains only), an
IP address or a CIDR range. Without one, any host is taken except ``localhost`` and loopback,
private, link-local, multicast, reserved and unspecified IP literals, so a tenant cannot
point the workers at the deployment's own network by address (a name that resolves there is
not caught: deployments that need that guarantee list their MES hosts).
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass
from urllib.parse import urlsplit

__all__ = ["HostPolicy", "UrlRefused"]


class UrlRefused(ValueError):
    """The URL may not be called; the message says why."""


def _ip(host: str) -> ipaddress.IPv4Address | ipaddress.IPv6Address | None:
    try:
        return ipaddress.ip_address(host.strip("[]"))
    except ValueError:
        return None


@dataclass(frozen=True)
class HostPolicy:
    entries: tuple[str, ...]

    @classmethod
    def parse(cls, setting: str) -> HostPolicy:
        return cls(tuple(e.strip().lower() for e in setting.split(",") if e.strip()))

    def _listed(self, host: str) -> bool:
        ip = _ip(host)
        for entry in self.entries:
            if entry.startswith("*."):
                if ip is None and host.endswith(entry[1:]) and host != entry[2:]:
                    return True
            elif "/" in entry:
                try:
                    if ip is not None and ip in ipaddress.ip_network(entry, strict=False):
                        return True
                except ValueError:
                    continue
            elif (ip is not None and _ip(entry) == ip) or host == entry:
                return True
        return False

    def check(self, url: str) -> str:
        """The URL's host when ``url`` may be called; :class:`UrlRefused` saying why otherwise."""
        try:
            parts = urlsplit(url)
            host = (parts.hostname or "").lower()
            _ = parts.port  # a malformed port raises here
        except ValueError as err:
            raise UrlRefused(f"not a valid URL: {err}") from None
        if parts.scheme not in ("http", "https"):
            raise UrlRefused(f"only http and https URLs are called, not {parts.scheme or 'no scheme'!r}")
        if not host:
            raise UrlRefused("the URL has no host")
        if parts.username or parts.password:
            raise UrlRefused("credentials in the URL are not sent; use the signature to authenticate")
        if self.entries:
            if not self._listed(host):
                raise UrlRefused(f"host {host!r} is not in DISASM_WEBHOOK_ALLOWED_HOSTS")
            return host
        ip = _ip(host)
        if host == "localhost" or host.endswith(".localhost"):
            raise UrlRefused("localhost is not called unless DISASM_WEBHOOK_ALLOWED_HOSTS lists it")
        if ip is not None and not ip.is_global:
            raise UrlRefused(
                f"{host} is not a public address; list it in DISASM_WEBHOOK_ALLOWED_HOSTS to call it"
            )
        return host
