# Conda environment for `snakemake --sdm conda`: the same pins as pyproject.toml
# (tests/packaging/test_packaging.py checks that the two lists agree).
name: obe
channels:
  - conda-forge
dependencies:
  - python=3.11  # made the committed figures (3.11.7); pyproject.toml admits 3.11 to 3.13
  - pip
  - pip:
      - numpy==2.4.6
      - torch==2.13.0
      - gymnasium==1.4.0
      - snakemake==9.27.1
      - matplotlib==3.11.2
      - seaborn==0.13.2
      - pandas==2.3.3
      - scipy==1.17.1
      - rliable==1.2.0
      - arch==7.2.0
      - pyyaml==6.0.4
      - jsonschema==4.26.0
      - tqdm==4.70.1
      - numba==0.68.1
      - markdown==3.11.4
      - pygments==2.21.0
      - -e ..
