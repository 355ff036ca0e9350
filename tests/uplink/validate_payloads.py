#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Validates uplink messages against docs/uplink.schema.json.

Usage: validate_payloads.py SCHEMA MESSAGES [--min N]
MESSAGES has one message per line: TOPIC <tab> PAYLOAD. The topic's last levels choose the
definition (.../samples, .../tower, .../event, .../alarm/<id>, .../status). Exit 0 when every
message is valid (and there are at least N), 1 otherwise, printing each invalid one.
"""
import json
import sys

import jsonschema


def definition_for(topic):
    levels = topic.split("/")
    if len(levels) >= 2 and levels[-2] == "alarm":
        return "alarm_message"
    return {"samples": "sensor_topic", "tower": "tower_message", "event": "event_message",
            "status": "status_message"}.get(levels[-1])


def main():
    schema_path, messages_path = sys.argv[1], sys.argv[2]
    minimum = int(sys.argv[4]) if len(sys.argv) > 4 and sys.argv[3] == "--min" else 1
    with open(schema_path, encoding="utf-8") as f:
        schema = json.load(f)
    jsonschema.Draft202012Validator.check_schema(schema)
    bad = 0
    count = 0
    with open(messages_path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            line = line.rstrip("\n")
            if not line:
                continue
            topic, _, payload = line.partition("\t")
            name = definition_for(topic)
            if name is None:
                print(f"{messages_path}:{number}: topic {topic}: not a plumb/v1 topic")
                bad += 1
                continue
            sub = {"$schema": schema["$schema"], "$defs": schema["$defs"], "$ref": f"#/$defs/{name}"}
            try:
                jsonschema.validate(json.loads(payload), sub, cls=jsonschema.Draft202012Validator)
            except (jsonschema.ValidationError, json.JSONDecodeError) as e:
                print(f"{messages_path}:{number}: {topic}: {e}")
                bad += 1
            count += 1
    if count < minimum:
        print(f"{messages_path}: {count} messages, expected at least {minimum}")
        return 1
    print(f"{count} messages valid" if bad == 0 else f"{bad} of {count} messages invalid")
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
