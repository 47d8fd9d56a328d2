// The URL that `odestudy serve --port 0` prints on its stdout once it listens (shared by the
// browser tests, the fps probe and the stream timing). Rejects when the process cannot start or
// exits first, with why(code) as the message.
export function servedUrl(child, why) {
  return new Promise((resolve, reject) => {
    let out = '';
    child.stdout.on('data', (d) => {
      out += d;
      const m = /http:\/\/\S+/.exec(out);
      if (m) resolve(m[0]);
    });
    child.on('error', reject);
    child.on('exit', (code) => reject(new Error(why(code))));
  });
}
