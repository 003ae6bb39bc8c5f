"""One way to build an agent, for every command: `build_agent(AgentOptions(...))`.

Every part is picked by its registry name: the robot (`agent.robots.ROBOTS`), the channel
(`dialogue.CHANNELS`; on a robot that speaks, `agent.robots.ROBOT_CHANNELS` gives the robot's own
voice instead of the terminal), the question policy (`dialogue.POLICIES`), the new KB's
combination rule (`knowledge.RULES`) and the feature extractor (`perception.extractors.EXTRACTORS`).
The parts are built in the order that lets a mistake fail before anything moves: the extractor's
name is checked, the web page served (a port in use fails here), the robot connected, the state
folder taken, its KB and scene model read. Each part is handed what it needs when it is made;
nothing is rewired afterwards. `BuiltAgent.close` (or `with`) gives everything back.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from dialogue import Channel, make_channel, make_policy
from knowledge import NormKB
from knowledge.rules import DEFAULT_RULE

from .loop import Agent, AgentConfig
from . import robots
from .robots import ROBOT_CHANNELS, Robot, RobotOptions
from .state import StateDir
from .thresholds import policy_thresholds


@dataclass
class WebOptions:
    """The answer page beside the channel (`--channel web`): where it is served."""

    host: str = "127.0.0.1"
    port: int = 8080


@dataclass
class AgentOptions:
    """What an agent is made of, by name (each a key of its registry), and its settings."""

    robot: str = "sim"  # ROBOTS
    # the robot kind's options (ROBOT_OPTIONS[robot]: PepperOptions, SimOptions), or a mapping of
    # their fields (a Pepper's qi_url, a sim's frame source, ...); or a function that gives them,
    # called when the robot is made (after the page is served: a password is asked for then)
    robot_options: RobotOptions | Mapping[str, Any] | Callable[[], RobotOptions | Mapping[str, Any]] = field(
        default_factory=dict)
    channel: str = "terminal"  # CHANNELS; "web": the page beside the terminal (or the robot's voice)
    channel_options: dict[str, Any] = field(default_factory=dict)  # the oracle's truth table, ...
    speech: bool = False  # a speaking robot also takes spoken yes/no answers
    web: WebOptions | None = None  # where the page is served, for channel "web"
    channel_wrap: Callable[[Channel], Channel] | None = None  # e.g. EchoChannel: print every turn
    policy: str = "uncertainty"  # POLICIES
    seed: int = 0  # the policy's (and, unless model_params say otherwise, the scene model's)
    rule: str = DEFAULT_RULE  # RULES: a new KB's rule (a KB read from `state` keeps its own)
    prior: bool = True  # a new context starts from the contexts it resembles (knowledge/prior.py)
    extractor: str | None = None  # EXTRACTORS (a network or a feature space); None: no camera
    features: str | None = None  # FEATURES; None: as the extractor's name says
    weights: str | None = None
    device: str = "cpu"
    background: bool = False  # build the extractor on a thread while the session's files are read
    scene: str | None = None  # the scene model's feature space without an extractor (precomputed clips)
    model_params: dict[str, Any] | None = None  # CBCLPR's (default: the seed)
    state: StateDir | Path | None = None  # a path is opened (and closed) here; a StateDir is the caller's
    config: AgentConfig = field(default_factory=AgentConfig)
    tour: set[str] | None = None  # the ids of the tour under way (Agent.tour)
    notify: Callable[[str], None] | None = None
    say: Callable[[str], None] = print  # where the page's address is told


@dataclass
class BuiltAgent:
    """An agent and the parts a front end still talks to; `close` gives them all back."""

    agent: Agent
    robot: Robot  # as built and set up (the agent's may be a FrameTap around it, for the page)
    human: Channel  # the channel the person (or simulated human) is on, before any wrap or page
    state: StateDir | None
    web: Any = None  # dialogue.web.WebParts (server, page, channel, keyboard), for channel "web"
    webview: Any = None  # agent.webview.WebView feeding that page
    tablet: str | None = None  # the address Pepper's tablet shows, if it shows the page
    read_line: Callable[[str], str] = input  # a prompt between places (through the page's keyboard reader)
    _stack: contextlib.ExitStack = field(default_factory=contextlib.ExitStack, repr=False)

    def close(self) -> None:
        """Give back what was built, last first: the robot, the page, the state folder. Safe twice."""
        self._stack.close()

    def __enter__(self) -> "BuiltAgent":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def build_agent(options: AgentOptions) -> BuiltAgent:
    """Build the agent `options` describe (module docstring); whatever fails on the way, what
    was built before it is given back."""
    o = options
    with contextlib.ExitStack() as stack:
        extractor = _extractor(o)  # its name is checked now, before anything is served or moved
        served = None
        state = o.state
        if isinstance(state, Path):
            state = stack.enter_context(StateDir(state))  # held by this session until it ends
        if o.channel == "web":  # served now: a port in use fails before the robot moves
            from .webview import serve_web_page

            where = o.web or WebOptions()
            # the state folder keeps the page's token: a restarted session keeps the phone's page
            served = serve_web_page(where.host, where.port, out=o.say,
                                    token_source=state.web_token if state is not None else None)
            stack.callback(served.server.close)
        robot_options = robots.robot_options(o.robot, o.robot_options() if callable(o.robot_options)
                                             else o.robot_options)
        robot = robots.make_robot(o.robot, options=robot_options)
        robot.setup()  # connect first: a robot that is not there fails before the network loads
        stack.callback(robot.close)
        kb = state.load_kb(o.rule) if state is not None else NormKB(o.rule)
        if o.prior:  # a new place starts from the places it resembles (knowledge/prior.py)
            from knowledge.prior import Priors, sidecar

            kb.use_priors(Priors.load(sidecar(state.kb)) if state is not None else Priors())
        if isinstance(extractor, LazyExtractor):
            extractor.start()  # loads on a thread once the session's files are read
        model = _model(o, extractor, state)
        human = _human(o, robot)
        channel: Channel = o.channel_wrap(human) if o.channel_wrap else human
        seen_by: Any = robot
        web = webview = tablet = None
        if served is not None:  # the page answers too, and shows what the robot sees, decides and learns
            from dialogue.web import HearsAnswers, answer_on_page

            from .robots import ShowsWebview
            from .webview import FrameTap, WebView, show_on_tablet

            # a spoken yes or no races the page and the keyboard
            listen = human.listen if o.speech and isinstance(human, HearsAnswers) else None
            web = answer_on_page(served, human, kb=kb, listen=listen)
            channel = web.channel
            # a listener of the session (agent.session.Session): the front end hands it on
            webview = WebView(web.page, kb, questions=lambda: web.channel.answered)
            seen_by = FrameTap(robot, web.page.show_frame, web.page.show_status)
            if isinstance(robot, ShowsWebview):
                tablet = show_on_tablet(robot, web.server, str(getattr(robot_options, "qi_url", "")))
        policy = make_policy(o.policy, seed=o.seed, thresholds=policy_thresholds(o.config.thresholds))
        agent = Agent(seen_by, channel, kb, policy, model=model, extractor=extractor, config=o.config,
                      state=state, tour=o.tour, notify=o.notify)
        if web is not None:  # the page's "forget the last place" (issue 32)
            from .webview import forget_handler

            web.page.last_place.offer(forget_handler(agent))
        built = BuiltAgent(agent, robot, human, state, web=web, webview=webview, tablet=tablet,
                           read_line=web.channel.read_line if web is not None else input)
        built._stack = stack.pop_all()
        return built
    raise AssertionError("unreachable")  # pragma: no cover


def _human(o: AgentOptions, robot: Robot) -> Channel:
    """The channel the words are said on: the robot's own voice where it has one (Pepper) for a
    person at the terminal (or beside the page), else the registry's channel."""
    if o.channel in ("terminal", "web"):
        if o.robot in ROBOT_CHANNELS:
            return ROBOT_CHANNELS[o.robot](robot, speech=o.speech)
        return make_channel("terminal", **o.channel_options)
    return make_channel(o.channel, **o.channel_options)


def _extractor(o: AgentOptions) -> Any:
    if o.extractor is None:
        return None
    if o.background:
        return LazyExtractor(o.extractor, features=o.features, weights=o.weights, device=o.device)
    from perception import make_extractor

    return make_extractor(o.extractor, features=o.features, weights=o.weights, device=o.device)


def _model(o: AgentOptions, extractor: Any, state: StateDir | None) -> Any:
    """The session's scene model (read from `state` when it has one), for the extractor's feature
    space or `scene`; None without either."""
    space = o.scene or (extractor.name if extractor is not None else None)
    if space is None:
        return None
    if o.model_params is not None:
        params = o.model_params
    else:  # a place far from the class it is named as waits aside (issue 32; perception/corrections.py)
        from perception.corrections import ASIDE_GATE

        params = {"seed": o.seed, "aside_gate": ASIDE_GATE}
    if state is not None:
        return state.load_model(space, **params)
    from perception import CBCLPR

    return CBCLPR(extractor=space, **params)


class LazyExtractor:
    """A `FeatureExtractor` built on a thread (torch's import and the network's load take a
    second or two) from when the session's KB is read (`start`) while the scene model is read,
    the channel set up and the first place's frames taken: `embed` waits for it. Its name, which
    the scene model is checked against, is known at once, and an extractor that cannot be built
    fails here, before the robot moves, where that can be told without building it."""

    def __init__(self, extractor: str, *, features: str | None = None, weights: str | None = None,
                 device: str = "cpu") -> None:
        import os

        from perception.extractors import EXTRACTORS, feature_space, make_extractor, split_feature_space

        network, named = split_feature_space(extractor)
        if network not in EXTRACTORS:
            make_extractor(extractor)  # raises the PerceptionError that names the choices
        self.name = feature_space(network, (features or "pooled") if named == "pooled" else named)
        if weights and not os.path.isfile(weights):
            make_extractor(extractor, features=features, weights=weights)  # its error, now
        self._build = dict(features=features, weights=weights, device=device)
        self._extractor, self._future = extractor, None

    def start(self) -> None:
        from concurrent.futures import ThreadPoolExecutor

        from perception.extractors import make_extractor

        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="normbot-extractor")
        self._future = pool.submit(make_extractor, self._extractor, **self._build)
        pool.shutdown(wait=False)

    def result(self) -> Any:
        if self._future is None:
            self.start()
        return self._future.result()  # type: ignore[union-attr]

    @property
    def device(self) -> str:
        return str(self._build["device"])

    @property
    def dimension(self) -> int:
        """The feature vectors' length (waits for the network)."""
        return int(self.result().dimension)

    def embed(self, frames: Any) -> Any:
        return self.result().embed(frames)
