"""What ``clare translate`` and ``clare paraphrase`` share: the backend options, and the backend."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Mapping

from clare import bundled
from clare.dsl.llm.backends import Backend
from clare.dsl.llm.openai_compat import OpenAIBackend, OpenAIConfig
from clare.dsl.llm.replay import ReplayBackend
from clare.errors import UsageError

DEFAULT_REPLAY = bundled.EXAMPLES / "transcripts"


def add_backend_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("backend")
    g.add_argument("--backend", choices=("openai", "replay"), default="openai",
                   help="openai: an OpenAI-compatible chat-completions server (default); "
                        "replay: answers recorded in transcripts, offline")
    g.add_argument("--base-url", help="the server's base URL, e.g. http://127.0.0.1:8080/v1 "
                                      "(default: $OPENAI_BASE_URL)")
    g.add_argument("--model", help="model name (default: $OPENAI_MODEL, else the first the "
                                   "server lists)")
    g.add_argument("--api-key-env", default="OPENAI_API_KEY", metavar="VAR",
                   help="environment variable holding the API key, if the server needs one "
                        "(default: OPENAI_API_KEY; the key is never an option)")
    g.add_argument("--timeout", type=float, default=120.0, metavar="S",
                   help="seconds to wait for one answer (default: 120)")
    g.add_argument("--retries", type=int, default=3, metavar="N",
                   help="retries on HTTP 429 and 5xx, with backoff (default: 3)")
    g.add_argument("--backoff", type=float, default=1.0, metavar="S",
                   help="first backoff in seconds, doubled each retry; Retry-After wins "
                        "(default: 1)")
    g.add_argument("--temperature", type=float, default=0.0,
                   help="sampling temperature (default: 0)")
    g.add_argument("--max-tokens", type=int, default=None, metavar="N",
                   help="most tokens per answer (default: the server's)")
    g.add_argument("--replay", action="append", metavar="PATH",
                   help="transcript file or folder to replay from (repeatable; default: "
                        "examples/transcripts/)")
    g.add_argument("--replay-strict", action="store_true",
                   help="replay only on an exact prompt match (not on the user turns alone)")


def make_backend(args: argparse.Namespace, environ: Mapping[str, str] | None = None
                 ) -> tuple[Backend, tuple[str, ...]]:
    """The backend the options ask for, and the secrets to scrub from everything written."""
    if args.backend == "replay":
        paths = args.replay or [str(DEFAULT_REPLAY)]
        return ReplayBackend.from_paths(paths, strict=args.replay_strict), ()
    if not (math.isfinite(args.timeout) and math.isfinite(args.backoff)
            and math.isfinite(args.temperature)):
        raise UsageError("--timeout, --backoff and --temperature must be finite numbers",
                         hint="e.g. --timeout 60")
    if args.retries < 0 or args.timeout <= 0 or args.backoff < 0:
        raise UsageError("--timeout must be positive, --retries and --backoff not negative")
    if args.max_tokens is not None and args.max_tokens < 1:
        raise UsageError("--max-tokens must be positive")
    config = OpenAIConfig.from_env(
        base_url=args.base_url, model=args.model, api_key_env=args.api_key_env,
        environ=os.environ if environ is None else environ, timeout_s=args.timeout,
        retries=args.retries, backoff_s=args.backoff, temperature=args.temperature,
        max_tokens=args.max_tokens)
    backend = OpenAIBackend(config)
    return backend, backend.secrets
