#!/usr/bin/env python3
"""Relay a TCP port outside scripts/netns to a Unix socket inside it.

    scripts/foxglove_relay.py --listen 127.0.0.1:8765 --unix target/foxglove.sock

scripts/main_job.sh --foxglove runs the nodes and the Foxglove bridge inside
scripts/netns (a network namespace with only loopback), where a browser on
this machine cannot reach them. The bridge also listens on a Unix socket in
the filesystem (`-p unix_socket:=PATH`), which is reachable from every
network namespace; this script listens on a TCP port outside and copies the
bytes of each connection to and from a new connection to that socket. It
opens no DDS and reads nothing of what it relays. Standard library only.
"""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys


async def pipe(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
    try:
        while True:
            chunk = await reader.read(65536)
            if not chunk:
                break
            writer.write(chunk)
            await writer.drain()
    except (ConnectionError, OSError):
        pass
    finally:
        try:
            writer.close()
        except OSError:
            pass


async def serve(host: str, port: int, path: str) -> None:
    async def on_client(r: asyncio.StreamReader, w: asyncio.StreamWriter) -> None:
        try:
            ur, uw = await asyncio.open_unix_connection(path)
        except OSError as e:
            print(f"foxglove_relay: cannot reach {path}: {e} (is the bridge up?)", file=sys.stderr)
            w.close()
            return
        await asyncio.gather(pipe(r, uw), pipe(ur, w))

    server = await asyncio.start_server(on_client, host, port)
    addrs = ", ".join(f"{s.getsockname()[0]}:{s.getsockname()[1]}" for s in server.sockets)
    print(f"foxglove_relay: ws://{addrs} -> unix:{path}", file=sys.stderr, flush=True)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    async with server:
        await stop.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--listen", default="127.0.0.1:8765", metavar="HOST:PORT")
    ap.add_argument("--unix", required=True, metavar="PATH")
    a = ap.parse_args()
    host, _, port = a.listen.rpartition(":")
    try:
        asyncio.run(serve(host or "127.0.0.1", int(port), a.unix))
    except OSError as e:
        print(f"foxglove_relay: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
