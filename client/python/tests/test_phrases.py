"""Regions, phrases and their goals through the Python client against a real semmapd: the
typed answers (PhraseAnswer, its parse, Region, Goal) and the errors' PhraseProblem."""
import math

import numpy as np
import pytest

import semmap
import scene

# The board of scene.py split into two objects side by side with a gap between them: its left
# part (seen from the robot; +y in the map) a chair, its right part a tv.
CHAIR_COLS, TV_COLS = slice(120, 152), slice(168, 200)
# A kitchen around the board (2 m ahead of the robot), a hall behind the robot.
KITCHEN = semmap.Region("Kitchen", [(1.0, -1.0), (3.0, -1.0), (3.0, 1.0), (1.0, 1.0)])
HALL = {"name": "The   Hall", "polygon": [[-3, -1], [-1, -1], [-1, 1], [-3, 1]],
        "floor_z_m": 0.0, "ceiling_z_m": 2.5}


def mask(cols):
    m = np.zeros((scene.H, scene.W), bool)
    m[scene.ROWS, cols] = True
    return m


def room(client, name, frames=4):
    """A session with the chair and the tv of the split board and both regions; answers the
    session, the chair and the tv."""
    s = client.create_session(name, **scene.SPEC)
    for i in range(frames):
        client.post_frame(s, i * 0.1, intrinsics=scene.K, transforms=[scene.ROBOT, scene.CAMERA],
                          depth=scene.depth_m(), colour=scene.colour(),
                          instances=[semmap.Instance("chair", 0.9, mask=mask(CHAIR_COLS)),
                                     semmap.Instance("tv", 0.9, mask=mask(TV_COLS))])
    client.put_regions(s, [KITCHEN, HALL])
    objects = {o.class_name: o for o in client.objects(s).objects}
    assert sorted(objects) == ["chair", "tv"], objects
    return s, objects["chair"], objects["tv"]


def inside(point, polygon):
    """Whether (x, y) is inside the polygon (even-odd rule)."""
    x, y = point[0], point[1]
    n, odd = len(polygon), False
    for i in range(n):
        (x0, y0), (x1, y1) = polygon[i], polygon[(i + 1) % n]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            odd = not odd
    return odd


def test_regions_are_replaced_listed_and_in_the_details(client, name):
    s = client.create_session(name)
    assert client.regions(s) == [] and client.session(s).regions == []
    stored = client.put_regions(s, [KITCHEN, HALL])
    # Names come back canonical; the rest as given (a Region and a dict alike).
    assert [r.name for r in stored] == ["kitchen", "the hall"]
    assert stored[0].polygon == KITCHEN.polygon and stored[0].floor_z_m is None
    assert (stored[1].floor_z_m, stored[1].ceiling_z_m) == (0.0, 2.5)
    assert all(isinstance(r, semmap.Region) for r in stored)
    assert client.regions(s) == stored
    assert client.session(s).regions == stored
    # Bad regions are refused and change nothing.
    with pytest.raises(semmap.InvalidArgument):
        client.put_regions(s, [KITCHEN, semmap.Region("KITCHEN", [(5, 5), (6, 5), (6, 6)])])
    with pytest.raises(semmap.InvalidArgument):
        client.put_regions(s, [semmap.Region("line", [(0, 0), (1, 1)])])
    assert client.regions(s) == stored
    # An empty list removes them all.
    assert client.put_regions(s, []) == []
    assert client.regions(s) == []


def test_regions_survive_a_restart(own_server, name):
    own_server.start()
    with semmap.Client(own_server.url) as c:
        s = c.create_session(name)
        stored = c.put_regions(s, [KITCHEN, HALL])
    assert own_server.stop() == 0
    own_server.start()
    with semmap.Client(own_server.url) as c:
        assert c.regions(s.id) == stored
        assert c.session(s.id).regions == stored


def test_a_phrase_answers_its_objects_and_how_it_was_read(client, name):
    s, chair, tv = room(client, name)
    answer = client.query(s, "the chair")
    assert isinstance(answer, semmap.PhraseAnswer)
    assert answer.phrase == "the chair" and answer.object_ids == [chair.id]
    assert answer.objects[0].object == chair and answer.count == 1
    assert not answer.ambiguous and not answer.goal and answer.region is None
    assert answer.reading and "chair" in answer.reading
    np_ = answer.parse.object
    assert isinstance(np_, semmap.NounPhrase)
    assert (np_.head_class, np_.determiner, np_.plural) == ("chair", "the", False)
    assert answer.parse.corrections == [] and answer.parse.order == ""

    near = client.query(s, "the chair next to the tv")
    assert near.object_ids == [chair.id]
    [relation] = near.parse.object.relations
    assert isinstance(relation, semmap.Relation)
    assert relation.relation == "near" and relation.words == "next to"
    assert [o.head_class for o in relation.objects] == ["tv"]

    inside_kitchen = client.query(s, "the tv in the kitchen")
    assert inside_kitchen.object_ids == [tv.id]
    assert inside_kitchen.parse.object.relations[0].region == "kitchen"

    assert client.query(s, "how many chairs").count == 1

    # From a given point: the distance is the centroid's.
    nearest = client.query(s, "the nearest chair", (0.0, 0.0, 0.0))
    assert nearest.parse.object.superlative == "nearest"
    assert nearest.objects[0].distance_m == pytest.approx(math.dist((0, 0, 0), chair.centroid),
                                                          abs=1e-3)

    # One typo is corrected and reported.
    typo = client.query(s, "the chiir")
    assert typo.object_ids == [chair.id]
    assert [(c.written, c.read_as, c.position) for c in typo.parse.corrections] == [
        ("chiir", "chair", 1)]


def test_the_goal_of_a_phrase_for_an_object_and_for_a_region(client, name):
    s, chair, _ = room(client, name)
    by_phrase = client.goal(s, phrase="go to the chair")
    by_object = client.goal(s, object_id=chair.id)
    assert by_phrase.object == chair and by_phrase.region is None
    assert by_phrase.position == pytest.approx(by_object.position, abs=1e-6)
    assert by_phrase.yaw == pytest.approx(by_object.yaw, abs=1e-6)
    assert by_phrase.query is not None and by_phrase.query.goal
    assert by_phrase.query.parse.order == "go to" and by_phrase.query.object_ids == [chair.id]
    # The class and object forms work as they did.
    assert client.goal(s, "chair").object.id == chair.id
    assert client.goal(s, object_id=chair.id).query is None

    kitchen = client.goal(s, phrase="go to the kitchen")
    assert kitchen.object is None and kitchen.region.name == "kitchen"
    assert kitchen.query.parse.targets_region and kitchen.query.parse.region == "kitchen"
    assert inside(kitchen.position, KITCHEN.polygon), kitchen.position
    assert kitchen.position[2] == 0.0


def test_errors_say_which_word_or_part_failed(client, name):
    s, _, _ = room(client, name)
    with pytest.raises(semmap.InvalidArgument) as word:
        client.query(s, "the chxxr next to the tv")
    problem = word.value.phrase
    assert isinstance(problem, semmap.PhraseProblem)
    assert (problem.word, problem.position, problem.offset) == ("chxxr", 1, 4)
    assert "chair" in problem.suggestions and "chxxr" in word.value.message
    assert word.value.details["phrase"]["suggestions"] == problem.suggestions
    # The goal route reads phrases alike.
    with pytest.raises(semmap.InvalidArgument) as goal_word:
        client.goal(s, phrase="go to the chxxr")
    assert goal_word.value.phrase.word == "chxxr"

    with pytest.raises(semmap.NotFound) as nothing:
        client.query(s, "the chair on the tv")
    assert nothing.value.phrase is not None and nothing.value.phrase.word == ""
    assert "tv" in nothing.value.phrase.failed_part, nothing.value.phrase
    with pytest.raises(semmap.NotFound) as no_region_goal:
        client.goal(s, phrase="go to the cup in the kitchen")
    assert no_region_goal.value.phrase is not None

    # An empty phrase is a 400 without a phrase problem.
    with pytest.raises(semmap.InvalidArgument) as empty:
        client.query(s, "")
    assert empty.value.phrase is None
    # Other errors carry none either.
    with pytest.raises(semmap.NotFound) as missing:
        client.query("000000000000", "the chair")
    assert missing.value.phrase is None
