"""The ``openai`` checker: any OpenAI-compatible chat-completions endpoint.

OpenAI, vLLM, llama.cpp ``llama-server``, Ollama, LM Studio: POST ``{base_url}/chat/completions``
with ``temperature: 0``. With ``structured = "auto"`` it first asks for a JSON-schema
answer (``response_format: json_schema``, strict), falls back to JSON mode and then to
plain text if the server rejects that (HTTP 400/422), and remembers what worked. Retries
timeouts, connection errors, 429 and 5xx with exponential backoff, honouring
``Retry-After`` (and ``retry-after-ms``), within a total time budget per batch.
Only the standard library is used (urllib).
"""

from __future__ import annotations

import email.utils
import http.client
import json
import math
import socket
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Callable
from typing import Any, Protocol

from scenekit.errors import ConfigError
from scenekit.materials.checkers.base import (
    CheckerConfig,
    CheckerError,
    CheckRequest,
    FailureKind,
    StructuredMode,
)
from scenekit.materials.checkers.classes import clean_text
from scenekit.materials.checkers.keys import resolve_key

__all__ = ["OpenAIChecker"]

MAX_RESPONSE_BYTES = 8 << 20
_RETRY_STATUS = frozenset({408, 409, 425, 429, 500, 502, 503, 504})
_FALLBACK: dict[StructuredMode, StructuredMode] = {
    "json_schema": "json_object",
    "json_object": "off",
}
_LOOPBACK = frozenset({"127.0.0.1", "localhost", "::1", "[::1]"})


class _Headers(Protocol):
    def get(self, name: str) -> str | None: ...


def _retry_after_s(headers: _Headers | None) -> float | None:
    """Seconds from ``retry-after-ms`` or ``Retry-After`` (seconds or an HTTP date)."""
    if headers is None:
        return None
    ms = headers.get("retry-after-ms")
    if ms:
        try:
            value = float(ms) / 1000.0
            if math.isfinite(value):
                return max(value, 0.0)
        except ValueError:
            pass
    raw = headers.get("Retry-After")
    if not raw:
        return None
    try:
        value = float(raw)
        return max(value, 0.0) if math.isfinite(value) else None
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(raw)
    except (TypeError, ValueError):
        return None
    return max(when.timestamp() - time.time(), 0.0)


class _Attempt(Exception):
    """One failed attempt: whether to retry, and how long the server asked us to wait."""

    def __init__(
        self,
        message: str,
        kind: FailureKind,
        retry: bool,
        wait_s: float | None = None,
        *,
        fallback: bool = False,
    ) -> None:
        super().__init__(message)
        self.message, self.kind, self.retry, self.wait_s = message, kind, retry, wait_s
        self.fallback = fallback


class _NoRedirect(urllib.request.HTTPRedirectHandler):
    """Redirects are errors: a POST must not turn into a GET, nor the key go to another host."""

    def redirect_request(
        self,
        req: urllib.request.Request,
        fp: Any,
        code: int,
        msg: str,
        headers: Any,
        newurl: str,
    ) -> urllib.request.Request | None:
        return None


class OpenAIChecker:
    """A checker backed by an OpenAI-compatible ``/chat/completions`` endpoint."""

    name = "openai"

    def __init__(
        self,
        config: CheckerConfig,
        *,
        sleep: Callable[[float], None] = time.sleep,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not config.model:
            raise ConfigError(
                "the openai checker needs a model",
                hint="pass --model NAME (e.g. gpt-4o-mini, qwen2.5:7b)",
            )
        parsed = urllib.parse.urlsplit(config.base_url)
        if parsed.scheme not in ("http", "https") or not parsed.netloc:
            raise ConfigError(
                f"checker base URL {config.base_url!r} is not an http(s) URL",
                hint="e.g. --base-url http://127.0.0.1:11434/v1",
            )
        self.config = config
        self.model: str = config.model
        self.url = config.base_url.rstrip("/") + "/chat/completions"
        self.structured: StructuredMode = (
            "json_schema" if config.structured == "auto" else config.structured
        )
        self._auto = config.structured == "auto"
        self._key = self._api_key(config)
        self._sleep, self._clock = sleep, clock
        handlers: list[urllib.request.BaseHandler] = [_NoRedirect()]
        if parsed.hostname in _LOOPBACK:
            handlers.append(urllib.request.ProxyHandler({}))  # never send loopback via a proxy
        self._opener = urllib.request.build_opener(*handlers)
        self.requests_sent = 0

    @classmethod
    def from_config(cls, config: CheckerConfig) -> OpenAIChecker:
        """Build from settings."""
        return cls(config)

    @staticmethod
    def _api_key(config: CheckerConfig) -> str | None:
        """The key for ``config.base_url``, only where the user allowed it (``checkers.keys``)."""
        return resolve_key(config.api_key_env, config.base_url)

    # -- one request ---------------------------------------------------------------------

    def _body(self, request: CheckRequest) -> dict[str, Any]:
        body: dict[str, Any] = {
            "model": self.model,
            "messages": [
                {"role": "system", "content": request.system},
                {"role": "user", "content": request.user},
            ],
            "temperature": 0,
            "max_tokens": self.config.max_tokens,
            "stream": False,
        }
        if self.structured == "json_schema":
            body["response_format"] = {
                "type": "json_schema",
                "json_schema": {
                    "name": "material_check",
                    "strict": True,
                    "schema": dict(request.json_schema),
                },
            }
        elif self.structured == "json_object":
            body["response_format"] = {"type": "json_object"}
        return body

    def _post(self, body: dict[str, Any], timeout_s: float) -> str:
        data = json.dumps(body, ensure_ascii=False).encode("utf-8")
        headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if self._key:
            headers["Authorization"] = f"Bearer {self._key}"
        req = urllib.request.Request(self.url, data=data, headers=headers, method="POST")
        self.requests_sent += 1
        try:
            with self._opener.open(req, timeout=timeout_s) as resp:
                raw: bytes = resp.read(MAX_RESPONSE_BYTES + 1)
        except urllib.error.HTTPError as exc:
            status = exc.code
            detail = _error_detail(exc)
            wait = _retry_after_s(exc.headers)
            exc.close()
            if status == 429:
                raise _Attempt(
                    f"rate limited (HTTP 429){detail}", "rate-limit", True, wait
                ) from None
            if status in (400, 422) and self._auto and self.structured in _FALLBACK:
                raise _Attempt(f"HTTP {status}{detail}", "http", False, fallback=True) from None
            raise _Attempt(
                f"HTTP {status}{detail}", "http", status in _RETRY_STATUS, wait
            ) from None
        except TimeoutError:
            raise _Attempt(f"no answer within {timeout_s:g} s", "timeout", True) from None
        except urllib.error.URLError as exc:
            if isinstance(exc.reason, TimeoutError | socket.timeout):
                raise _Attempt(f"no answer within {timeout_s:g} s", "timeout", True) from None
            raise _Attempt(f"cannot reach {self.url}: {exc.reason}", "connection", True) from None
        except (http.client.HTTPException, ConnectionError, OSError) as exc:
            raise _Attempt(f"connection to {self.url} failed: {exc}", "connection", True) from None
        if len(raw) > MAX_RESPONSE_BYTES:
            raise _Attempt(
                f"response is larger than {MAX_RESPONSE_BYTES} bytes", "bad-response", False
            )
        return _content(raw)

    # -- the protocol --------------------------------------------------------------------

    def ask(self, request: CheckRequest) -> str:
        """POST the batch, retrying within the budget; the assistant message's text."""
        cfg = self.config
        deadline = self._clock() + cfg.max_total_s
        attempts = 0
        failures = 0
        while True:
            remaining = deadline - self._clock()
            if remaining <= 0:
                raise CheckerError(
                    f"gave up after {attempts} attempts: time budget of {cfg.max_total_s:g} s spent",
                    kind="timeout",
                    attempts=attempts,
                )
            attempts += 1
            try:
                return self._post(self._body(request), min(cfg.timeout_s, remaining))
            except _Attempt as err:
                if err.fallback:  # the server refused response_format: ask more simply
                    self.structured = _FALLBACK[self.structured]
                    continue
                if not err.retry or failures >= cfg.retries:
                    tail = f" (after {attempts} attempts)" if attempts > 1 else ""
                    raise CheckerError(
                        err.message + tail, kind=err.kind, attempts=attempts
                    ) from None
                delay = cfg.backoff_s * (2.0**failures) if err.wait_s is None else err.wait_s
                failures += 1
                if self._clock() + delay >= deadline:
                    raise CheckerError(
                        f"{err.message}; retry in {delay:g} s would exceed the time budget of "
                        f"{cfg.max_total_s:g} s",
                        kind=err.kind,
                        attempts=attempts,
                    ) from None
                self._sleep(delay)


def _error_detail(exc: urllib.error.HTTPError) -> str:
    """``: <message>`` from an OpenAI-style error body, cut short; empty if none."""
    try:
        raw = exc.read(4096)
        doc = json.loads(raw)
        message = doc.get("error", {}).get("message") if isinstance(doc, dict) else None
    except (OSError, ValueError, AttributeError, http.client.HTTPException):
        return ""
    if not isinstance(message, str) or not message.strip():
        return ""
    return ": " + clean_text(message, 160)  # the server's words are untrusted too


def _content(raw: bytes) -> str:
    """The first choice's message content; CheckerError-worthy problems as _Attempt."""
    try:
        doc = json.loads(raw)
    except ValueError:
        raise _Attempt("response is not JSON", "bad-response", False) from None
    try:
        choice = doc["choices"][0]
        message = choice["message"]
        finish = choice.get("finish_reason")
    except (KeyError, IndexError, TypeError):
        raise _Attempt("response has no choices[0].message", "bad-response", False) from None
    if not isinstance(message, dict):
        raise _Attempt("response has no choices[0].message", "bad-response", False)
    if message.get("refusal"):
        raise _Attempt("the model refused to answer", "refusal", False)
    if finish == "length":
        raise _Attempt(
            "answer was cut off (finish_reason: length); raise max_tokens or use smaller batches",
            "truncated",
            False,
        )
    content = message.get("content")
    if not isinstance(content, str) or not content.strip():
        raise _Attempt("response has an empty message", "bad-response", False)
    return content
