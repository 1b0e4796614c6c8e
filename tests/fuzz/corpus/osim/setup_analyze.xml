<?xml version="1.0" encoding="UTF-8"?>
<OpenSimDocument Version="30000">
  <AnalyzeTool name="arm">
    <model_file> arm.osim </model_file>
    <force_set_files> reserves.xml more.xml </force_set_files>
    <results_directory> out </results_directory>
    <initial_time> 0 </initial_time>
    <final_time> 1 </final_time>
    <AnalysisSet name="Analyses"><objects>
      <StaticOptimization name="so"><on> true </on>
        <activation_exponent> 2 </activation_exponent>
        <use_muscle_physiology> true </use_muscle_physiology>
      </StaticOptimization>
    </objects></AnalysisSet>
    <ControllerSet><objects><ControlSetController><controls_file> c.xml </controls_file>
    </ControlSetController></objects></ControllerSet>
    <coordinates_file> walk.mot </coordinates_file>
    <time_range> 0 1 </time_range>
    <lowpass_cutoff_frequency_for_coordinates> 6 </lowpass_cutoff_frequency_for_coordinates>
  </AnalyzeTool>
</OpenSimDocument>
