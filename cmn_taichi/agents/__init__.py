"""Navigation agents behind one interface (``reset`` then ``act``), all driven by the same
evaluator: CMN and RMN (:mod:`.bayes_navigator`) and the random policy RND (:mod:`.random_agent`);
:func:`cmn_taichi.agents.base.make_agent` builds one by name. (Nothing is imported here: the
Taichi kernels must not load before :func:`cmn_taichi.runtime.init_taichi`.)"""
