#!/usr/bin/env python3
"""Drives a real headless Chromium through the clinic dashboard as a clinician would, over
the DevTools protocol on a pipe (--remote-debugging-pipe: no port, no websocket library):
types the user and password into the login form and submits it, waits for the patients'
table, opens a patient's progress, then one of their sessions. Waits for states, never for
fixed times. Prints one JSON object of what each view showed; exit 1 with one line when a
view did not appear, 77 when chromium is missing.

  dashboard_browser.py URL USER PASSWORD_FILE SPKI_SHA256_BASE64 ARTEFACT_DIR
"""
import base64
import fcntl
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time


class Browser:
    def __init__(self, executable, profile, spki, log):
        to_browser_r, self.to_browser = os.pipe()
        self.from_browser, from_browser_w = os.pipe()
        # Above fd 4, so that placing them on 3 and 4 in the child clobbers neither.
        high = [fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10) for fd in (to_browser_r, from_browser_w)]
        os.close(to_browser_r)
        os.close(from_browser_w)
        to_browser_r, from_browser_w = high

        def child_pipes():  # the browser reads commands on fd 3, answers on fd 4 (inheritable)
            os.dup2(to_browser_r, 3)
            os.dup2(from_browser_w, 4)

        self.process = subprocess.Popen(
            [executable, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--remote-debugging-pipe", "--user-data-dir=" + profile, "--window-size=1280,900",
             # the hub's self-signed certificate, pinned by its public key's SHA-256
             "--ignore-certificate-errors-spki-list=" + spki, "about:blank"],
            close_fds=False, preexec_fn=child_pipes,
            stdout=subprocess.DEVNULL, stderr=log)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self.buffer = b""
        self.next_id = 0
        self.session = None

    def send(self, method, params=None, timeout_s=60):
        self.next_id += 1
        message = {"id": self.next_id, "method": method, "params": params or {}}
        if self.session:
            message["sessionId"] = self.session
        os.write(self.to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        while True:
            while b"\0" in self.buffer:
                raw, self.buffer = self.buffer.split(b"\0", 1)
                answer = json.loads(raw)
                if answer.get("id") == self.next_id:
                    if "error" in answer:
                        raise RuntimeError(f"{method}: {answer['error']}")
                    return answer.get("result", {})
            if time.monotonic() > deadline:
                raise RuntimeError(f"{method}: no answer within {timeout_s} s")
            chunk = os.read(self.from_browser, 1 << 16)
            if not chunk:
                raise RuntimeError(f"{method}: the browser closed its pipe")
            self.buffer += chunk

    def evaluate(self, expression):
        result = self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                                "awaitPromise": True})
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait_for(self, expression, what, timeout_s=90):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.evaluate(expression):
                return
            time.sleep(0.1)
        message = self.evaluate("document.getElementById('message').textContent")
        raise RuntimeError(f"{what} did not appear within {timeout_s} s (page message: {message!r})")

    def type_into(self, element_id, text):
        self.evaluate(f"document.getElementById({json.dumps(element_id)}).focus()")
        self.send("Input.insertText", {"text": text})

    def screenshot(self, path):
        with open(path, "wb") as out:
            out.write(base64.b64decode(self.send("Page.captureScreenshot")["data"]))

    def close(self):
        try:
            self.session = None
            self.send("Browser.close", timeout_s=10)
        except (RuntimeError, OSError):
            pass
        try:
            self.process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


def main():
    url, user, password_file, spki, artefacts = sys.argv[1:6]
    executable = shutil.which("chromium") or shutil.which("chromium-browser")
    if not executable:
        print("SKIP: chromium is missing (deploy/bootstrap.sh installs it)")
        return 77
    os.makedirs(artefacts, exist_ok=True)
    with open(password_file) as f:
        password = f.read().strip()
    profile = tempfile.mkdtemp(prefix="armcap-hub-browser.")
    browser = Browser(executable, profile, spki, open(os.path.join(artefacts, "chromium.log"), "w"))
    seen = {}
    try:
        target = browser.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        browser.session = browser.send("Target.attachToTarget",
                                       {"targetId": target, "flatten": True})["sessionId"]
        browser.send("Page.enable")
        browser.send("Runtime.enable")
        browser.send("Page.navigate", {"url": url})
        browser.wait_for("!!document.getElementById('login') && !document.getElementById('login').hidden",
                         "the login form")
        seen["patients_before_login"] = browser.evaluate(
            "document.querySelectorAll('#patients tr.patient').length")
        browser.type_into("login-name", user)
        browser.type_into("login-password", password)
        browser.evaluate("document.getElementById('login-submit').click()")
        browser.wait_for("document.querySelectorAll('#patients tr.patient').length > 0 && "
                         "!document.getElementById('patients-view').hidden", "the patients' table")
        seen["user"] = browser.evaluate("document.getElementById('user').textContent")
        seen["patients"] = browser.evaluate("""[...document.querySelectorAll('#patients tr.patient')].map((tr) => ({
            kiosk: tr.dataset.kiosk, name: tr.querySelector('.name').textContent,
            count: tr.querySelector('.count').textContent, last: tr.querySelector('.last').textContent,
            adherence: tr.querySelector('.adherence').textContent,
            flags: [...tr.querySelectorAll('.flag')].map((f) => f.className.replace('flag ', ''))}))""")
        seen["login_cookie_visible_to_script"] = browser.evaluate("document.cookie.includes('armcap_hub_login')")
        browser.screenshot(os.path.join(artefacts, "patients.png"))

        kiosk = seen["patients"][0]["kiosk"]
        browser.evaluate(f"document.querySelector('#patients tr.patient[data-kiosk={json.dumps(kiosk)}]').click()")
        browser.wait_for("!document.getElementById('patient-view').hidden && "
                         "document.querySelectorAll('#patient-sessions tr.session').length > 0 && "
                         "document.querySelectorAll('#adherence .day').length === 90",
                         "the patient's progress")
        seen["progress"] = browser.evaluate("""({
            kiosk: location.hash, title: document.getElementById('patient-title').textContent,
            figures: [...document.querySelectorAll('#progress-plots figure')].map((f) => f.dataset.measure),
            points: document.querySelectorAll('#progress-plots circle.progress-point').length,
            session_days: document.querySelectorAll('#adherence .day.session').length,
            sessions: [...document.querySelectorAll('#patient-sessions tr.session')].map((tr) => tr.dataset.uid)})""")
        browser.screenshot(os.path.join(artefacts, "progress.png"))

        uid = seen["progress"]["sessions"][0]
        browser.evaluate(f"document.querySelector('#patient-sessions tr.session[data-uid={json.dumps(uid)}]').click()")
        browser.wait_for("!document.getElementById('session-view').hidden && "
                         "document.querySelectorAll('#angle-plot path.trace').length === 4",
                         "the session's angle plot")
        seen["session"] = browser.evaluate("""({
            uid: location.hash.replace('#/session/', ''),
            title: document.getElementById('session-title').textContent,
            traces: [...document.querySelectorAll('#angle-plot path.trace')].map((p) => p.dataset.joint),
            nan_in_paths: [...document.querySelectorAll('path')].some((p) => (p.getAttribute('d') || '').includes('NaN')),
            joints: document.querySelectorAll('#joints tr.joint').length,
            measures: document.querySelectorAll('#measures tr.measure').length,
            movements: document.querySelectorAll('#movements tbody tr').length})""")
        browser.screenshot(os.path.join(artefacts, "session.png"))
        with open(os.path.join(artefacts, "session.html"), "w") as out:
            out.write(browser.evaluate("document.documentElement.outerHTML"))

        browser.evaluate("document.getElementById('logout').click()")
        browser.wait_for("!document.getElementById('login').hidden", "the login form after logging out")
        seen["after_logout_status"] = browser.evaluate("fetch('/api/patients').then((r) => r.status)")
    except RuntimeError as e:
        print(json.dumps(seen))
        print(f"FAIL: {e}")
        return 1
    finally:
        browser.close()
        shutil.rmtree(profile, ignore_errors=True)
    print(json.dumps(seen))
    return 0


if __name__ == "__main__":
    sys.exit(main())
