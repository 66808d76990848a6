"""Plan a scene and hold the plan to the checker: the helper the scene-class tests share."""
from segman_ros.core import planner
from segman_ros.core.checker import check_plan


def solved(scene, seed=0, options=None, time_limit=60):
    """The plan of ``scene``, which must pass the plan checker."""
    plan = planner.plan(scene, options, seed=seed, time_limit=time_limit)
    report = check_plan(scene, plan, options)
    assert report.ok, report.summary()
    return plan


def delivered(scene, seed=0, options=None, time_limit=60):
    """``solved``, and its last pick-and-place puts the goal object in the goal region."""
    plan = solved(scene, seed, options, time_limit)
    end = plan.steps[-1].place_pose
    assert scene.goal.contains(end.x, end.y)
    return plan
