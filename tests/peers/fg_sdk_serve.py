"""Serves an MCAP's messages with the Foxglove SDK's WebSocket server (PyPI foxglove-sdk), a peer
of sitescan's live-link client.

Usage: fg_sdk_serve.py FILE.mcap
Prints `PORT <n>` once listening (a free loopback port), waits until a client subscribed to every
channel, logs every message in file order with its log time, prints `DONE <count>`, and stops
when the client disconnects (or after 60 s).
"""
import sys
import threading
import time

import foxglove
from foxglove import Channel, Schema
from mcap.reader import make_reader


def main() -> None:
    path = sys.argv[1]
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = summary.schemas
        channels = {}
        for cid, ch in summary.channels.items():
            s = schemas.get(ch.schema_id)
            schema = Schema(name=s.name, encoding=s.encoding, data=s.data) if s else None
            channels[cid] = Channel(ch.topic, schema=schema, message_encoding=ch.message_encoding)

        subscribed = set()
        gone = threading.Event()
        everything = threading.Event()

        class Listener(foxglove.ServerListener):
            def on_subscribe(self, client, channel):
                subscribed.add(channel.topic)
                if len(subscribed) == len(channels):
                    everything.set()

            def on_unsubscribe(self, client, channel):
                subscribed.discard(channel.topic)
                if not subscribed:
                    gone.set()

        server = foxglove.start_server(host="127.0.0.1", port=0, server_listener=Listener())
        print(f"PORT {server.port}", flush=True)
        if not everything.wait(30):
            print("no client subscribed to every channel", file=sys.stderr)
            server.stop()
            sys.exit(1)
        count = 0
        for _schema, channel, message in reader.iter_messages(log_time_order=True):
            channels[channel.id].log(message.data, log_time=message.log_time)
            count += 1
            if count % 200 == 0:
                time.sleep(0.02)  # let the server's queue drain to a loopback client
        print(f"DONE {count}", flush=True)
        gone.wait(60)
        server.stop()


if __name__ == "__main__":
    main()
