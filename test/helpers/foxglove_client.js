// Test helper: a Foxglove-protocol viewer built on the open-source client library that Lichtblick
// and Foxglove Studio use (@foxglove/ws-protocol, with the `ws` WebSocket of Node).
//
//   node foxglove_client.js URL SUBPROTOCOL TOPIC COUNT TIMEOUT_S [vanish]
//
// It offers SUBPROTOCOL, subscribes to TOPIC once advertised (* = every channel), and when COUNT messages have come
// (or TIMEOUT_S passed, or the server closed) prints one JSON line: the subprotocol the server
// answered in, every advertised channel, and the messages' payloads (CDR, base64). With `vanish`
// it prints GOT3 after three messages and stops reading (a stalled viewer), until it is killed.
'use strict';
const { FoxgloveClient } = require('@foxglove/ws-protocol');
const WebSocket = require('ws');

const [url, subprotocol, topic, count, timeout, mode] = process.argv.slice(2);
const ws = new WebSocket(url, [subprotocol]);
const client = new FoxgloveClient({ ws });
const channels = {};
const messages = [];
let subscribed = false;
let done = false;

function finish() {
  if (done) return;
  done = true;
  const line = JSON.stringify({ protocol: ws.protocol, channels: Object.values(channels), messages });
  // a pipe is written asynchronously: exit once the whole line is out, not at once
  process.stdout.write(line + '\n', () => process.exit(0));
}

client.on('advertise', (list) => {
  for (const c of list) {
    channels[c.topic] = c;
    if ((c.topic === topic || topic === '*') && !(subscribed && topic !== '*')) {
      client.subscribe(c.id);
      subscribed = true;
    }
  }
});
client.on('message', ({ data }) => {
  if (done) return;
  messages.push(Buffer.from(data.buffer, data.byteOffset, data.byteLength).toString('base64'));
  if (mode === 'vanish' && messages.length === 3) {
    console.log('GOT3');
    ws.pause();   // stops reading: the kernel's buffers fill until the test kills this process
    return;
  }
  if (mode !== 'vanish' && messages.length >= Number(count)) finish();
});
client.on('error', (e) => console.error(String(e)));
client.on('close', finish);
setTimeout(finish, Number(timeout) * 1000);
