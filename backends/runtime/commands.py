"""`laban serve`, `laban edge`, `laban perform`: thin handlers over laban.backends.runtime.

Nothing heavy at module level: FastAPI, uvicorn, numpy, placo and MuJoCo load inside the
handlers.
"""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="run the gesture service (sentences -> scores, scores -> trajectories)")
    p.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8700, help="port (default 8700)")
    p.add_argument("--workers", type=int, default=1, metavar="N", help="worker processes (default 1)")
    p.add_argument("--timeout", type=float, default=10.0, metavar="S", help="request timeout [s] (default 10)")
    p.add_argument("--max-body", type=int, default=64 * 1024, metavar="BYTES", help="request body limit (default 65536)")
    p.add_argument("--body-timeout", type=float, default=5.0, metavar="S",
                   help="seconds a client has to send its request body (default 5; 408 after)")
    p.add_argument("--engine", default="default", help="gesture engine: default or paper")
    p.add_argument("--token-file", metavar="FILE",
                   help="require `Authorization: Bearer TOKEN` (the file's content) on every path but /healthz "
                        "(default: $LABAN_TOKEN if set)")
    p.add_argument("--no-auth", action="store_true",
                   help="serve a non-loopback address without a token (refused otherwise)")
    p.add_argument("--access-log", action="store_true", help="log every request (never the token)")
    p.add_argument("--compile-cache", metavar="DIR",
                   help="keep compiled answers here across restarts, keyed by the request and a fingerprint of "
                        "laban's files and the installed packages (default: compiled/ in laban's cache folder)")
    p.add_argument("--no-compile-cache", action="store_true", help="keep compiled answers in memory only")
    p.set_defaults(handler=cmd_serve)

    p = sub.add_parser("edge", help="perform sentences on a robot (stdin lines, or POST /v1/say with --listen)")
    _runtime_args(p)
    p.add_argument("--listen", type=int, default=None, metavar="PORT",
                   help="accept POST /v1/say {text, word_times?} on 127.0.0.1:PORT instead of reading stdin")
    p.add_argument("--wav", metavar="OUT.wav", help="write each sentence's speech here (implies --speak; the last one stays)")
    p.set_defaults(handler=cmd_edge)

    p = sub.add_parser("perform", help="perform one sentence end to end (gesture, compile, drive)")
    p.add_argument("text", metavar="TEXT", help="the sentence")
    _runtime_args(p)
    p.add_argument("--render", metavar="OUT.mp4", help="record a video of the MuJoCo playback (.mp4 or .gif)")
    p.add_argument("--word-times", metavar="JSON|FILE",
                   help='word marks [["word", start_s, end_s?], ...] (inline JSON or a file): synchronized mode')
    p.add_argument("--json", action="store_true", help="print the performance as JSON")
    p.add_argument("--wav", metavar="OUT.wav", help="write the speech as WAV on the performance clock (implies --speak)")
    p.add_argument("--timeline", metavar="OUT.json", help="write the timeline: words with times, strokes, schedule, trajectory")
    p.set_defaults(handler=cmd_perform)


def _runtime_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", "-r", default="pepper", help="bundled robot name or robot.toml path (default pepper)")
    p.add_argument("--server", metavar="URL", help="ask this `laban serve` for the gesture (fallback: local engine)")
    p.add_argument("--server-timeout", type=float, default=0.3, metavar="S",
                   help="seconds to wait for the server before using the local engine (default 0.3)")
    p.add_argument("--token-file", metavar="FILE",
                   help="the server's bearer token (default: $LABAN_TOKEN if set)")
    p.add_argument("--driver", choices=("mujoco", "naoqi", "jsonl"), default="mujoco", help="where to perform (default mujoco)")
    p.add_argument("--output", "-o", metavar="FILE", help="jsonl driver: write here instead of stdout")
    p.add_argument("--naoqi-url", default="tcp://127.0.0.1:9559", metavar="URL", help="naoqi driver: the robot")
    p.add_argument("--wpm", type=float, default=150.0, help="speech rate for open-loop timing [words/min] (default 150)")
    p.add_argument("--seed", type=int, default=None, help="random choices with this seed (default deterministic)")
    p.add_argument("--engine", default="default", help="local gesture engine: default or paper")
    p.add_argument("--no-speech", action="store_true", help="do not speak with espeak-ng even when it is installed")
    p.add_argument("--no-realtime", action="store_true", help="run the driver as fast as possible (tests, files)")
    p.add_argument("--precompile", action="store_true", help="compile the whole gesture library at start-up")
    p.add_argument("--speak", action="store_true",
                   help="synthesize the speech with espeak-ng's library and put the stroke on the trigger word's onset")
    p.add_argument("--voice", default="en", help="espeak-ng voice for --speak (default en)")
    p.add_argument("--pitch", type=int, default=50, help="espeak-ng pitch 0-99 for --speak (default 50)")


def cmd_serve(args: argparse.Namespace) -> int:
    import os

    from laban.lang.errors import Diagnostic, LabanError, Severity

    from .auth import TOKEN_ENV, check_exposure, load_token

    if args.workers < 1 or not (0 < args.port < 65536) or args.timeout <= 0 or args.max_body < 1 or args.body_timeout <= 0:
        raise LabanError(Diagnostic("RUN-E003", Severity.ERROR, "--workers >= 1, --port 1..65535, --timeout > 0, "
                                    "--body-timeout > 0, --max-body > 0"))
    if args.no_auth and args.token_file:
        raise LabanError(Diagnostic("RUN-E003", Severity.ERROR, "--no-auth and --token-file contradict each other"))
    token = None if args.no_auth else load_token(args.token_file)
    check_exposure(args.host, token, args.no_auth)
    if args.no_auth and os.environ.get(TOKEN_ENV):
        print(f"laban serve: --no-auth: ${TOKEN_ENV} is ignored, the service is open", file=sys.stderr)
    if args.no_compile_cache and args.compile_cache:
        raise LabanError(Diagnostic("RUN-E003", Severity.ERROR, "--no-compile-cache and --compile-cache contradict "
                                    "each other"))
    from .compile_worker import single_threaded_blas

    single_threaded_blas()  # before numpy's import (the engine's thread), for this process and its workers
    pool = None
    if args.workers == 1:  # the compile process starts first; its warm-up waits for the engine on a busy machine
        from .compile_worker import start_process

        pool = start_process(hold=True)
    store = None
    if not args.no_compile_cache:
        from .compile_store import default_dir

        store = args.compile_cache or str(default_dir())
    import uvicorn

    # ws="none": the service has no WebSocket route, and uvicorn's default imports the
    # websockets library at start-up (0.04-0.05 s of CPU on a restart's path)
    common = dict(host=args.host, port=args.port, log_level="info", access_log=args.access_log,
                  timeout_keep_alive=30, ws="none")
    if args.workers > 1:  # processes: each builds its own app from the environment
        os.environ.update(LABAN_MAX_BODY=str(args.max_body), LABAN_TIMEOUT=str(args.timeout),
                          LABAN_BODY_TIMEOUT=str(args.body_timeout), LABAN_ENGINE=args.engine,
                          LABAN_COMPILE_CACHE=store or "")
        if token is not None:
            os.environ[TOKEN_ENV] = token  # to the workers through the environment, never argv
        else:
            os.environ.pop(TOKEN_ENV, None)
        uvicorn.run("laban.backends.runtime.front:app_factory", factory=True, workers=args.workers, **common)
        return 0
    from .front import Front
    from .service import ServiceConfig

    # uvicorn listens with the front at once (runtime.front: /healthz and compiles, no
    # FastAPI); the app is built on a thread, then the gesture engine loads
    front = Front(ServiceConfig(max_body=args.max_body, timeout=args.timeout, body_timeout=args.body_timeout,
                                engine=args.engine, token=token, compile_cache=store), pool=pool)
    server = uvicorn.Server(uvicorn.Config(front, **common))
    front.on_failure = lambda: setattr(server, "should_exit", True)
    try:
        server.run()
    except KeyboardInterrupt:
        pass
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
    if not server.started:  # as uvicorn.run: the socket could not be bound (port in use...)
        sys.exit(3)
    return 1 if front.failed else 0


def _runtime(args: argparse.Namespace):
    from . import EdgeRuntime

    from .auth import load_token

    speak = args.speak or bool(getattr(args, "wav", None))
    token = load_token(args.token_file) if args.server else None
    return EdgeRuntime(args.robot, engine=args.engine, seed=args.seed, wpm=args.wpm, server=args.server,
                       server_timeout=args.server_timeout, server_token=token, precompile=args.precompile,
                       speak=speak, voice=args.voice, pitch=args.pitch)


def _driver(args: argparse.Namespace, robot, render: str | None = None, wav: str | None = None):
    from .drivers import get_driver
    from .speech import WavFileSpeech, default_speech

    realtime = not args.no_realtime
    if wav and args.driver != "naoqi":
        sink = WavFileSpeech(wav)
        if args.driver == "mujoco":
            return get_driver("mujoco", robot, realtime=realtime and not render, speech=sink, render=render)
        return get_driver("jsonl", robot, out=args.output, realtime=realtime and args.output is None, speech=sink)
    if args.driver == "mujoco":
        return get_driver("mujoco", robot, realtime=realtime and not render,
                          speech=default_speech(args.wpm, not args.no_speech and realtime), render=render)
    if args.driver == "naoqi":
        return get_driver("naoqi", robot, url=args.naoqi_url)
    return get_driver("jsonl", robot, out=args.output, realtime=realtime and args.output is None,
                      speech=default_speech(args.wpm, not args.no_speech and realtime))


def _report(p, *, as_json: bool = False, file=sys.stderr) -> None:
    if as_json:
        print(json.dumps(p.to_json()), file=file)
        return
    s = p.schedule
    trig = f", trigger {p.trigger_word!r}" if p.trigger_word else ""
    print(f"{p.text!r} -> {p.concept}/{p.gesture}{trig} ({p.source}{', cached' if p.cache_hit else ''}, "
          f"{p.timings_ms.get('total', 0):.1f} ms): speech at {s.speech_start:.2f} s, motion at {s.motion_start:.2f} s "
          f"for {s.motion_duration:.2f} s, stroke at {s.stroke_time:.2f} s", file=file)
    for d in p.diagnostics:
        print(f"  {d.code} {d.severity.value}: {d.message}", file=file)


def _word_times(arg: str | None):
    if arg is None:
        return None
    from pathlib import Path

    from laban.lang.errors import Diagnostic, LabanError, Severity

    text = Path(arg).read_text(encoding="utf-8") if not arg.lstrip().startswith("[") and Path(arg).is_file() else arg
    try:
        return json.loads(text)
    except ValueError as e:
        raise LabanError(Diagnostic("RUN-E002", Severity.ERROR, f"--word-times is not JSON: {e}",
                                    hint='[["Hello", 0.0, 0.4], ["nice", 0.5], ...]')) from None


def cmd_perform(args: argparse.Namespace) -> int:
    from pathlib import Path

    rt = _runtime(args)
    marks = _word_times(args.word_times)
    if args.render and args.driver != "mujoco":
        from laban.lang.errors import Diagnostic, LabanError, Severity

        raise LabanError(Diagnostic("RUN-E003", Severity.ERROR, "--render needs --driver mujoco"))
    p = rt.perform(args.text, word_times=marks)
    if args.wav and p.speech is None:
        from laban.lang.errors import Diagnostic, LabanError, Severity

        raise LabanError(Diagnostic("RUN-E030", Severity.ERROR, "--wav: no speech was synthesized "
                                    + ("(--word-times given)" if marks is not None else "(espeak-ng's library is missing)"),
                                    None, "apt-get install espeak-ng libespeak-ng1; drop --word-times"))
    driver = _driver(args, rt.robot, render=args.render, wav=args.wav)
    with driver:
        rt.play(p, driver)
    if args.wav and args.driver == "naoqi":
        Path(args.wav).write_bytes(p.wav())
    if args.timeline:
        Path(args.timeline).write_text(json.dumps(p.timeline()) + "\n", encoding="utf-8")
    to_stdout = args.json and not (args.driver == "jsonl" and args.output is None)
    _report(p, as_json=args.json, file=sys.stdout if to_stdout else sys.stderr)
    for path in (args.render, args.wav, args.timeline):
        if path:
            print(f"wrote {path}", file=sys.stderr)
    return 0


def cmd_edge(args: argparse.Namespace) -> int:
    from laban.lang.errors import LabanError, render_all

    rt = _runtime(args)
    driver = _driver(args, rt.robot, wav=args.wav)
    quiet_stdout = args.driver == "jsonl" and args.output is None
    with driver:
        if args.listen is not None:
            from .say_server import SayServer

            def log(p):
                if isinstance(p, LabanError):
                    print(render_all(p.diagnostics), file=sys.stderr)
                else:
                    _report(p)

            srv = SayServer(rt, driver, port=args.listen, on_performance=log)
            print(f"laban edge: {rt.robot.name} via {args.driver}, POST http://127.0.0.1:{srv.port}/v1/say", file=sys.stderr)
            try:
                srv.serve_forever()
            finally:
                srv.shutdown()
            return 0
        status = 0
        for line in sys.stdin:
            text = line.strip()
            if not text:
                continue
            try:
                p = rt.perform(text)
                rt.play(p, driver)
            except LabanError as e:  # one bad sentence does not stop the robot
                print(render_all(e.diagnostics), file=sys.stderr)
                status = 1
                continue
            _report(p, file=sys.stderr if quiet_stdout else sys.stdout)
        return status
