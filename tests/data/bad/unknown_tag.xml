<scene version="3.0.0">
    <shape type="rectangle"/>
    <shap type="cube"/>
</scene>
