"""Copies the first SECONDS of an MCAP (schemas, channels and messages byte for byte) into a new
file, so that a peer that only plays in real time (`mcap-play`) serves a real recording in a
test's time. Usage: mcap_slice.py IN.mcap OUT.mcap SECONDS"""
import sys

from mcap.reader import make_reader
from mcap.writer import Writer


def main() -> None:
    src, dst, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        summary = reader.get_summary()
        w = Writer(out)
        w.start(profile=reader.get_header().profile, library="sitescan tests mcap_slice")
        schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channel_ids = {
            cid: w.register_channel(c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata)
            for cid, c in summary.channels.items()
        }
        start = None
        for _schema, channel, message in reader.iter_messages(log_time_order=True):
            start = message.log_time if start is None else start
            if message.log_time - start > seconds * 1e9:
                break
            w.add_message(channel_ids[channel.id], message.log_time, message.data, message.publish_time, message.sequence)
        w.finish()


if __name__ == "__main__":
    main()
