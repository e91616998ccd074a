"""A page of `pamjoint explore` in a real browser: Debian's chromium driven headless by
Selenium through chromedriver, for the tests and benchmarks/bench_explorer.py."""

import shutil
import time


def chromium():
    """A headless chromium (selenium's webdriver), or None when chromium, chromedriver or
    selenium is missing."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        return None
    driver = shutil.which("chromedriver")
    if driver is None or not shutil.which("chromium"):
        return None
    options = webdriver.ChromeOptions()
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1500,1300"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(driver), options=options)


TEXT = """
function text(n) {
  let s = "";
  if (n.shadowRoot) s += text(n.shadowRoot);
  for (const c of n.childNodes) {
    if (c.nodeType === 3) s += c.textContent;
    else if (c.nodeType === 1 && c.tagName !== "STYLE" && c.tagName !== "SCRIPT") s += text(c);
  }
  return s;
}
function input(n) {
  if (n.tagName === "INPUT") return n;
  for (const c of [n.shadowRoot, ...n.children]) {
    if (c) { const r = input(c); if (r) return r; }
  }
  return null;
}
"""
# type a value into the input of #name and press Enter; wait until #watch shows something
# else: [ms from the change to the new text, the text]
ENTER = (
    TEXT
    + """
const [name, value, watch, done] = arguments;
const shown = document.getElementById(watch), before = text(shown).trim();
const box = input(document.getElementById(name));
const t0 = performance.now();
box.value = value;
box.dispatchEvent(new Event("change"));
(function poll() {
  const now = text(shown).trim();
  if (now !== before) done([performance.now() - t0, now]);
  else if (performance.now() - t0 > 10000) done([-1, now]);
  else setTimeout(poll, 2);
})();
"""
)


def text(browser, name):
    """The text shown in the page's element #name (its shadow roots included)."""
    return browser.execute_script(
        TEXT + "const e = document.getElementById(arguments[0]); return e && text(e).trim();",
        name,
    )


def wait_for(browser, name, until, timeout=60.0):
    """The text of #name once ``until(text)`` holds (an AssertionError after ``timeout``)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = text(browser, name)
        if value and until(value):
            return value
        time.sleep(0.05)
    raise AssertionError(f"#{name} never showed what was expected (last: {value!r})")


def enter(browser, name, value, watch):
    """Type ``value`` into #name and press Enter: [ms until #watch changed (-1: not within
    10 s), what it shows then]."""
    return browser.execute_async_script(ENTER, name, value, watch)
