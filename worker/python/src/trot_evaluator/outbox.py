"""What a worker sends on its stream, in order, as the request iterator gRPC reads from its own
thread: messages queued by any thread (Hello, work requests, heartbeats, hand-backs), and the
results finished meanwhile, batched into one Results message with the slots they free (none
once the worker is stopping), as trot's Rust worker batches them. Closing it ends the stream.
"""

import collections
import threading

from . import wire


class Outbox:
    def __init__(self):
        self._ready = threading.Condition()
        self._messages = collections.deque()
        self._results = []
        self._asking = True
        self._closed = False

    def send(self, message):
        with self._ready:
            self._messages.append(message)
            self._ready.notify()

    def result(self, result):
        with self._ready:
            self._results.append(result)
            self._ready.notify()

    def stop_asking(self):
        """Results from now on free no slots: the worker wants no more tasks."""
        with self._ready:
            self._asking = False

    def close(self):
        with self._ready:
            self._closed = True
            self._ready.notify()

    def __iter__(self):
        while True:
            with self._ready:
                self._ready.wait_for(lambda: self._messages or self._results or self._closed)
                if self._results:
                    batch, self._results = self._results, []
                    slots = len(batch) if self._asking else 0
                    item = wire.message(results=wire.pb.Results(results=batch, slots=slots))
                elif self._messages:
                    item = self._messages.popleft()
                else:
                    return
            yield item
