# Experiments of issue 7 (the paper's Section V): bench/experiments/run drives `chorus sweep` and
# `chorus run` through the chorus binary; nothing to build here.
