// The semmapd API as the viewer uses it: JSON and binary requests with the bearer token when
// the server wants one, and the event stream read over fetch (EventSource cannot send the token).

export class ApiError extends Error {
  // `error`: the answer's whole "error" object (for a phrase, its "phrase" member says which
  // word or part failed), or null when the answer was not the API's error form.
  constructor(status, code, message, error = null) {
    super(message);
    this.status = status;
    this.code = code;
    this.error = error;
  }
}

export class Api {
  constructor(base = '') {
    this.base = base;
    this.token = sessionStorage.getItem('semmap-token') || '';
    // Called on a 401: returns a token to retry with, or null.
    this.askToken = async () => null;
  }

  headers() {
    return this.token ? { Authorization: `Bearer ${this.token}` } : {};
  }

  async request(path, options = {}) {
    for (;;) {
      const res = await fetch(this.base + path, { ...options, headers: this.headers() });
      if (res.status === 401) {
        const token = await this.askToken();
        if (token !== null) {
          this.token = token;
          sessionStorage.setItem('semmap-token', token);
          continue;
        }
      }
      if (!res.ok) {
        let code = 'http_error';
        let message = `HTTP ${res.status}`;
        let error = null;
        try {
          const body = await res.json();
          code = body.error.code;
          message = body.error.message;
          error = body.error;
        } catch (e) {
          // not the API's error form: keep the status
        }
        throw new ApiError(res.status, code, message, error);
      }
      return res;
    }
  }

  async json(path) {
    return (await this.request(path)).json();
  }

  async binary(path) {
    return (await this.request(path)).arrayBuffer();
  }

  async text(path) {
    return (await this.request(path)).text();
  }

  /**
   * Reads the server-sent events of `path` until `signal` aborts, reconnecting with
   * Last-Event-ID after a break. `onEvent(type, data, id)` gets each event; `onOpen()` is called
   * when the stream is connected (the server sends ": connected" first).
   */
  async stream(path, { onEvent, onOpen, onError, signal }) {
    let lastId = null;
    while (!signal.aborted) {
      try {
        const headers = this.headers();
        if (lastId !== null) headers['Last-Event-ID'] = lastId;
        const res = await fetch(this.base + path, { headers, signal });
        if (!res.ok) throw new ApiError(res.status, 'http_error', `events: HTTP ${res.status}`);
        const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
        let buffer = '';
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          buffer += value;
          let end;
          while ((end = buffer.indexOf('\n\n')) >= 0) {
            const block = buffer.slice(0, end);
            buffer = buffer.slice(end + 2);
            const event = parseEvent(block);
            if (event.comment === 'connected') onOpen?.();
            if (event.id !== null) lastId = event.id;
            if (event.type !== null) onEvent(event.type, JSON.parse(event.data), event.id);
          }
        }
      } catch (e) {
        if (signal.aborted) return;
        onError?.(e);
        if (e instanceof ApiError && e.status === 404) return;
      }
      // The server says "retry: 1000".
      await new Promise((resolve) => setTimeout(resolve, 1000));
    }
  }
}

// One block of "field: value" lines of an event stream.
function parseEvent(block) {
  const event = { id: null, type: null, data: '', comment: null };
  for (const line of block.split('\n')) {
    if (line.startsWith(':')) {
      event.comment = line.slice(1).trim();
      continue;
    }
    const colon = line.indexOf(':');
    const field = colon < 0 ? line : line.slice(0, colon);
    let value = colon < 0 ? '' : line.slice(colon + 1);
    if (value.startsWith(' ')) value = value.slice(1);
    if (field === 'id') event.id = value;
    else if (field === 'event') event.type = value;
    else if (field === 'data') event.data += (event.data ? '\n' : '') + value;
  }
  if (event.type === null && event.data) event.type = 'message';
  return event;
}
